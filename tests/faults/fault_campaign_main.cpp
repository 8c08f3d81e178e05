// The fault campaign as a program (.ci/fault-campaign): prints the table, exits 1 on any failure.
//   osteon_fault_campaign [--seed N] [--runs-per-kind N] [--combinations N] [--cycles N]
#include "fault_campaign.hpp"

#include <cstdio>
#include <cstdlib>
#include <cstring>

int main(int argc, char** argv) {
  osteon::faults::CampaignOptions o;
  for (int i = 1; i + 1 < argc; i += 2) {
    const long v = std::strtol(argv[i + 1], nullptr, 10);
    if (std::strcmp(argv[i], "--seed") == 0) o.seed = static_cast<std::uint64_t>(v);
    else if (std::strcmp(argv[i], "--runs-per-kind") == 0) o.runs_per_kind = static_cast<int>(v);
    else if (std::strcmp(argv[i], "--combinations") == 0) o.combination_runs = static_cast<int>(v);
    else if (std::strcmp(argv[i], "--cycles") == 0) o.cycles = static_cast<int>(v);
    else {
      std::fprintf(stderr, "unknown option %s\n", argv[i]);
      return 2;
    }
  }
  std::printf("fault campaign: seed %llu, %d runs per kind alone, %d combinations, %d cycles per run\n",
              static_cast<unsigned long long>(o.seed), o.runs_per_kind, o.combination_runs, o.cycles);
  const auto r = osteon::faults::run_campaign(o);
  std::fputs(osteon::faults::format_table(r).c_str(), stdout);
  return r.passed == r.runs ? 0 : 1;
}
