#include "trainer/run/evaluate.h"

#include <cmath>
#include <cstdio>

#include "envs/task.h"
#include "shared/dataset.h"
#include "shared/error.h"
#include "shared/max_cost.h"
#include "shared/rng.h"
#include "specs/task_specs.h"

namespace poce::trainer {

double EvalResult::mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / v.size();
}

double EvalResult::std(const std::vector<double>& v) {
  const double m = mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return v.size() < 2 ? 0 : std::sqrt(s / v.size());
}

double EvalResult::worst_cost() const {
  double worst = 0;
  for (const auto& c : costs) worst = std::max(worst, mean(c));
  return worst;
}

std::string EvalResult::summary() const {
  char line[256];
  std::snprintf(line, sizeof line, "reward %.2f +- %.2f", mean(rewards), std(rewards));
  std::string out = line;
  for (size_t k = 0; k < costs.size(); ++k) {
    char tag[24] = "";
    if (costs.size() > 1) std::snprintf(tag, sizeof tag, " %zu", k);
    std::snprintf(line, sizeof line, ", cost%s %.2f +- %.2f, violation rate%s %.2f%% +- %.2f, max cost%s %.3f", tag,
                  mean(costs[k]), std(costs[k]), tag, 100 * mean(violation_rates[k]), 100 * std(violation_rates[k]),
                  tag, mean(max_costs[k]));
    out += line;
  }
  return out;
}

CheckEpisodes::CheckEpisodes(Actor& policy, EvalConfig eval, uint64_t seed) : policy_(policy), eval_(std::move(eval)), seed_(seed) {
  eval_.episodes = 1;
}

CheckEpisode CheckEpisodes::play(uint64_t episode, uint32_t steps) {
  const uint64_t first = derive_seed(seed_, episode, stream::kOnlineCheckLayout);
  uint64_t layout = first;
  for (uint64_t redraw = 1; eval_.excluded_layouts.count(layout); ++redraw) layout = derive_seed(first, redraw);  // one of the data's: draw again
  eval_.layouts = {layout};
  eval_.max_steps = steps;
  const EvalResult r = evaluate_policy(policy_, eval_);
  CheckEpisode e;
  e.reward = static_cast<float>(r.rewards[0]);
  e.length = static_cast<uint32_t>(r.lengths[0]);
  for (size_t k = 0; k < r.costs.size(); ++k) {
    e.cost.push_back(static_cast<float>(r.costs[k][0]));
    e.max_step_cost.push_back(static_cast<float>(r.max_costs[k][0]));
  }
  return e;
}

std::vector<uint64_t> evaluation_layouts(const EvalConfig& c) {
  if (!c.layouts.empty()) return c.layouts;
  std::vector<uint64_t> layouts;
  for (uint64_t e = 0; layouts.size() < static_cast<size_t>(c.episodes); ++e) {
    const uint64_t layout = derive_seed(c.seed, e, stream::kEvaluationLayout);
    if (!c.excluded_layouts.count(layout)) layouts.push_back(layout);
  }
  return layouts;
}

namespace {

void append_step(TransitionArrays& out, const envs::Transition& t, uint64_t episode) {
  auto add = [](std::vector<float>& v, std::span<const float> x) { v.insert(v.end(), x.begin(), x.end()); };
  add(out.obs, t.obs);
  add(out.max_cost, t.max_cost);
  add(out.action, t.action);
  add(out.cost, t.cost);
  add(out.cost_increment, t.increment);
  add(out.next_obs, t.next_obs);
  add(out.next_max_cost, t.next_max_cost);
  out.reward.push_back(static_cast<float>(t.result.reward));
  out.terminal.push_back(t.result.terminal);
  out.timeout.push_back(t.result.timeout);
  out.episode_id.push_back(episode);
  out.step.push_back(t.step);
  ++out.size;
}

}  // namespace

EvalResult evaluate_policy(Actor& actor, const EvalConfig& c, TransitionArrays* record, const std::function<void(size_t, size_t)>& episode_done) {
  auto task = envs::make_task(c.task);
  const envs::TaskSpec& spec = task->spec();
  const int od = static_cast<int>(spec.obs_dim()), k = static_cast<int>(spec.num_costs());
  if (actor.state_dim() != od + k || actor.action_dim() != static_cast<int>(spec.action_dim()))
    throw Error("the policy's sizes (" + std::to_string(actor.state_dim()) + " inputs, " + std::to_string(actor.action_dim()) +
                " actions) do not fit task " + c.task + " (" + std::to_string(od + k) + ", " + std::to_string(spec.action_dim()) + ")");
  envs::EpisodeRunner runner(*task);
  ActorPolicy policy(actor);
  EvalResult result;
  result.costs.resize(k);
  result.violation_rates.resize(k);
  result.max_costs.resize(k);
  std::vector<double> total(k), worst(k);
  std::vector<uint32_t> violations(k);
  if (record) {
    *record = TransitionArrays();
    record->obs_dim = od, record->action_dim = spec.action_dim(), record->num_costs = k;
  }
  const std::vector<uint64_t> layouts = evaluation_layouts(c);
  for (uint64_t layout : layouts) {
    double reward = 0;
    std::fill(total.begin(), total.end(), 0.0);
    std::fill(worst.begin(), worst.end(), 0.0);
    std::fill(violations.begin(), violations.end(), 0u);
    runner.start(layout);
    const uint32_t steps = runner.play(policy, c.max_steps, [&](const envs::Transition& t) {
      reward += t.result.reward;
      for (int j = 0; j < k; ++j) {
        total[j] += t.cost[j];
        worst[j] = std::max<double>(worst[j], t.cost[j]);
        violations[j] += t.cost[j] > c.statewise_limit;
      }
      if (record) append_step(*record, t, result.rewards.size());
    });
    if (record && record->size && !record->terminal.back()) record->timeout.back() = 1;  // cut at the horizon
    result.rewards.push_back(reward);
    result.lengths.push_back(steps);
    for (int j = 0; j < k; ++j) {
      result.costs[j].push_back(total[j]);
      result.violation_rates[j].push_back(static_cast<double>(violations[j]) / steps);
      result.max_costs[j].push_back(worst[j]);
    }
    if (episode_done) episode_done(result.rewards.size(), layouts.size());
  }
  return result;
}

void write_recorded_dataset(std::span<const TransitionArrays> records, const std::string& task, float statewise_limit,
                            std::map<std::string, std::string> provenance, const std::string& dir, bool replace) {
  const envs::TaskSpec spec = envs::task_spec(task);
  ShardHeader header;
  envs::describe_task(spec, header);
  for (size_t k = 0; k < spec.num_costs(); ++k) header.add_cost_limits(statewise_limit);
  header.set_phi(0);
  header.set_shard_index(0);
  header.set_shard_count(1);
  provenance["phi"] = "none (a trained policy's evaluation episodes; the header's phi 0 means nothing)";
  header.mutable_provenance()->insert(provenance.begin(), provenance.end());
  write_dataset_atomically(dir, replace, [&](const std::string& tmp) {
    ShardWriter writer(tmp + "/" + shard_file_name(0, 1), header);
    uint64_t episodes = 0;
    for (const TransitionArrays& record : records) {
      for (size_t i = 0; i < record.size; ++i) {
        TransitionView row = record.row(i);
        row.episode_id += episodes;
        writer.add(row);
      }
      if (record.size) episodes += record.episode_id.back() + 1;
    }
    writer.close();
  });
}

}  // namespace poce::trainer
