#pragma once
// A dataset's episodes summed: what a learner reads of whole episodes (the online check's
// reward gate) and what the run reports of its data.
#include <cstdint>
#include <vector>

#include "shared/shard.h"

namespace poce::trainer {

// Each episode summed over its first `steps` steps: its reward and its first cost (an episode
// ends at a terminal or timeout transition).
struct EpisodeSums {
  std::vector<double> rewards, costs;
};
EpisodeSums episode_sums(const TransitionArrays& data, uint32_t steps);

}  // namespace poce::trainer
