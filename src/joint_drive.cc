#include "joint_drive.h"

namespace pchekov {
namespace internal {

JointDrive MakeJointDrive(const Robot& robot, const mjModel* m) {
  JointDrive drive;
  std::vector<bool> is_arm_dof(m->nv, false);
  for (int v : robot.dof_address()) is_arm_dof[v] = true;
  for (int j = 0; j < m->njnt; ++j) {
    const int type = m->jnt_type[j];
    if (is_arm_dof[m->jnt_dofadr[j]] || (type != mjJNT_HINGE && type != mjJNT_SLIDE)) continue;
    drive.hold.push_back(
        {m->jnt_qposadr[j], m->jnt_dofadr[j], robot.home_qpos()[m->jnt_qposadr[j]]});
  }

  drive.motor_dof.assign(m->nu, -1);
  drive.motor_gear.assign(m->nu, 0);
  for (int a = 0; a < m->nu; ++a) {
    const int trntype = m->actuator_trntype[a];
    if (trntype != mjTRN_JOINT && trntype != mjTRN_JOINTINPARENT) continue;
    const double gear = m->actuator_gear[6 * a];
    const bool motor =
        m->actuator_gaintype[a] == mjGAIN_FIXED && m->actuator_biastype[a] == mjBIAS_NONE &&
        m->actuator_dyntype[a] == mjDYN_NONE && gear != 0 && m->actuator_gainprm[a * mjNGAIN] == 1;
    const int j = m->actuator_trnid[2 * a];
    if (!motor || (m->jnt_type[j] != mjJNT_HINGE && m->jnt_type[j] != mjJNT_SLIDE)) continue;
    drive.motor_dof[a] = m->jnt_dofadr[j];
    drive.motor_gear[a] = gear;
  }

  // euler integrates joint damping implicitly: (M + h D) qacc_new = M qacc
  drive.implicit_damping = Eigen::VectorXd::Zero(m->nv);
  if (m->opt.integrator == mjINT_EULER) {
    for (int v = 0; v < m->nv; ++v) drive.implicit_damping[v] = m->opt.timestep * m->dof_damping[v];
  }
  return drive;
}

}  // namespace internal
}  // namespace pchekov
