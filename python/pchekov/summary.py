"""Plans and their executions side by side, as `pchekov summary` prints them."""


def planning_seconds(plan):
    """The planning time `pchekov summary` shows: deterministic Chekov's total, p-Chekov's
    iterations (planning and risk) summed."""
    if not plan.iterations or plan.planner == "chekov":
        return plan.timings["total"]
    return sum(it["planning_seconds"] + it["risk_seconds"] for it in plan.iterations)


def _rate(r):
    return "%5.1f%% [%4.1f, %4.1f]" % (100 * r.rate, 100 * r.lower, 100 * r.upper)


def summary_table(pairs):
    """The table of `pchekov summary` for [(plan, execution), ...], as one string."""
    lines = ["%-10s %9s %10s %8s %-26s %-26s %s" % (
        "planner", "plan (s)", "est. risk", "chance", "continuous collisions",
        "discrete collisions", "satisfied (<= 1.5 chance)")]
    for plan, execution in pairs:
        if execution.model_hash != plan.model_hash:
            raise ValueError("summary_table: an execution was run in another scene than its plan")
        lines.append("%-10s %9.3f %10.4f %8.3f %-26s %-26s %s" % (
            plan.planner, planning_seconds(plan), plan.total_risk, execution.chance,
            _rate(execution.continuous), _rate(execution.discrete),
            "yes" if execution.satisfies_continuous else "no"))
    runs = pairs[0][1].continuous.runs if pairs else 0
    lines.append("(collision rates: measured in %d noisy executions each in full MuJoCo dynamics, "
                 "with Clopper-Pearson 95%% intervals)" % runs)
    return "\n".join(lines)
