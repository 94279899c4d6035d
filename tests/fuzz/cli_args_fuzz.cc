// libFuzzer target: the CLI's argument handling (CLI11 with every subcommand and option). The
// input is split at newlines into argv; the command line is parsed as build/pchekov does, but the
// chosen command is not run. Parsing may only fail with CLI::ParseError (usage errors, --help) or
// pchekov::Error.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "commands.h"
#include "pchekov/error.h"

// main.cc holds AddCommands, ResolveScene and AddSceneOption
#define main pchekov_cli_main
#include "main.cc"
#undef main

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<std::string> args{"pchekov"};
  std::string current;
  for (size_t i = 0; i < size; ++i) {
    const char c = static_cast<char>(data[i]);
    if (c == '\n') {
      args.push_back(current);
      current.clear();
    } else {
      current += c;
    }
  }
  if (!current.empty()) args.push_back(current);
  if (args.size() > 64) return 0;
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());

  // the same registration as build/pchekov's main()
  CLI::App app{"pchekov"};
  std::string log_level = "warn";
  pchekov::cli::Run run;
  pchekov::cli::AddCommands(app, run, log_level);
  try {
    app.parse(static_cast<int>(argv.size()), argv.data());
  } catch (const CLI::ParseError&) {
  } catch (const pchekov::Error&) {
  }
  return 0;
}
