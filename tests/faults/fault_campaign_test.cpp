// The bounded fault campaign (label unit): every fault kind alone twice and 8 random
// combinations, 800 cycles each. The long one: bash .ci/fault-campaign (see README).
#include "fault_campaign.hpp"

#include <gtest/gtest.h>

TEST(FaultCampaign, EveryFaultAloneAndCombinedIsSurvivedCountedAndRecovered) {
  osteon::faults::CampaignOptions o;
  o.seed = 9;
  const auto r = osteon::faults::run_campaign(o);
  std::printf("%s", osteon::faults::format_table(r).c_str());
  EXPECT_EQ(r.runs, osteon::faults::kFaultKinds * o.runs_per_kind + o.combination_runs);
  EXPECT_EQ(r.passed, r.runs);
  for (const auto& f : r.failures) ADD_FAILURE() << f;
}
