#pragma once
// `osteon register`: flags only; the work is osteon::registration's.
#include <CLI/CLI.hpp>

#include <memory>

namespace osteon::cli {

// Adds the subcommand to `app`; `run` is set to the function that runs it once parsed.
struct RegisterCommand {
  CLI::App* cmd = nullptr;
  int run() const;
  struct Args;
  std::shared_ptr<Args> args;
};
RegisterCommand add_register_command(CLI::App& app);

}  // namespace osteon::cli
