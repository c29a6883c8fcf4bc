#include "envs/rollout.h"

namespace poce::envs {

EpisodeRunner::EpisodeRunner(Task& task)
    : task_(task),
      tracker_(task.spec().num_costs()),
      obs_(task.spec().obs_dim()),
      next_obs_(task.spec().obs_dim()),
      action_(task.spec().action_dim()),
      cost_(task.spec().num_costs()),
      increment_(task.spec().num_costs()),
      max_cost_(task.spec().num_costs()),
      next_max_cost_(task.spec().num_costs()) {}

}  // namespace poce::envs
