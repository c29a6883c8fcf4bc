#include "interop/exchange.h"

#include <google/protobuf/text_format.h>
#include <openssl/evp.h>

#include <cmath>
#include <cstring>
#include <deque>
#include <filesystem>
#include <memory>

#include "interop/arrays.h"
#include "shared/dataset.h"
#include "shared/error.h"
#include "shared/huge_pages.h"
#include "shared/max_cost.h"
#include "shared/parallel.h"
#include "shared/record_file.h"
#include "specs/task_specs.h"

namespace poce::interop {
namespace fs = std::filesystem;

namespace {

// Where each column lives in a format; `done` only in OmniSafe's, where terminal and
// timeout are extras.
struct Layout {
  std::string obs, next_obs, action, reward, cost, terminal, timeout, done, max_cost, next_max_cost, increment, episode_id, step;
  bool column_scalars;  // scalars stored N x 1 (OmniSafe) rather than N (D4RL)
  std::string name;
};

const Layout& layout_of(Format f) {
  static const Layout dsrl{"observations", "next_observations", "actions", "rewards", "costs", "terminals", "timeouts", "",
                           "max_costs", "next_max_costs", "cost_increments", "episode_ids", "steps", false, "DSRL HDF5"};
  static const Layout omnisafe{"obs", "next_obs", "action", "reward", "cost", "terminal", "timeout", "done",
                               "max_cost", "next_max_cost", "cost_increment", "episode_id", "step", true, "OmniSafe npz"};
  return f == Format::kDsrl ? dsrl : omnisafe;
}

constexpr const char* kHeaderKey = "poce_header";

std::string nth_cost_key(const Layout& l, size_t k) { return k == 0 ? l.cost : l.cost + "_" + std::to_string(k); }

// Column k of a row-major n x width matrix.
std::vector<float> column(const std::vector<float>& m, size_t width, size_t k) {
  std::vector<float> c = huge_vector<float>(m.size() / width);
  for (size_t i = 0; i < c.size(); ++i) c[i] = m[i * width + k];
  return c;
}

class Reader {
 public:
  Reader(const ArraySource& source, const Layout& layout) : s_(source), l_(layout) {}

  // The rows of a required key, checked against the first key read.
  Shape checked_shape(const std::string& key, bool matrix) {
    if (!s_.has(key)) throw Error(s_.path() + ": missing key '" + key + "' (a " + l_.name + " file holds " + required() + ")");
    const Shape shape = s_.shape(key);
    if (matrix && shape.cols == 0) throw fail(key, "is 1-D, expected rows x columns");
    if (!matrix && shape.cols > 1) throw fail(key, "has " + std::to_string(shape.cols) + " columns, expected one value per row");
    if (rows_key_.empty()) {
      rows_key_ = key;
      rows_ = shape.rows;
      if (rows_ == 0) throw fail(key, "has no rows");
    } else if (shape.rows != rows_) {
      throw fail(key, "has " + std::to_string(shape.rows) + " rows but '" + rows_key_ + "' has " + std::to_string(rows_));
    }
    return shape;
  }
  std::vector<float> finite_floats(const std::string& key, bool matrix, size_t* width = nullptr) {
    const Shape shape = checked_shape(key, matrix);
    std::vector<float> v = s_.floats(key);
    for (size_t i = 0; i < v.size(); ++i)
      if (!std::isfinite(v[i]))
        throw fail(key, "row " + std::to_string(i / shape.width()) + (matrix ? " column " + std::to_string(i % shape.width()) : "") + " is " +
                            (std::isnan(v[i]) ? "NaN" : "infinite"));
    if (width) *width = shape.width();
    return v;
  }
  std::vector<uint8_t> flags(const std::string& key) {
    checked_shape(key, false);
    return s_.flags(key);
  }
  std::vector<uint64_t> integers(const std::string& key) {
    checked_shape(key, false);
    return s_.integers(key);
  }
  Error fail(const std::string& key, const std::string& what) const { return Error(s_.path() + ": key '" + key + "' " + what); }

 private:
  std::string required() const {
    std::string keys = l_.obs + ", " + l_.next_obs + ", " + l_.action + ", " + l_.reward + ", " + l_.cost + ", ";
    return keys + (l_.done.empty() ? l_.terminal + ", " + l_.timeout : l_.done);
  }
  const ArraySource& s_;
  const Layout& l_;
  std::string rows_key_;
  size_t rows_ = 0;
};

struct Foreign {
  TransitionArrays arrays;
  std::string header_text;
  std::string episode_ends;  // how episodes were delimited, for the provenance
};

Foreign read_foreign(const ArraySource& s, const Layout& l, uint32_t episode_steps) {
  Reader r(s, l);
  Foreign f;
  TransitionArrays& a = f.arrays;
  a.obs = r.finite_floats(l.obs, true, &a.obs_dim);
  size_t next_width = 0;
  a.next_obs = r.finite_floats(l.next_obs, true, &next_width);
  if (next_width != a.obs_dim)
    throw r.fail(l.next_obs, "has " + std::to_string(next_width) + " columns but '" + l.obs + "' has " + std::to_string(a.obs_dim));
  a.action = r.finite_floats(l.action, true, &a.action_dim);
  a.reward = r.finite_floats(l.reward, false);
  a.size = a.reward.size();
  // Costs: the first under the plain key, the others (our exports) under key_1, key_2, ...
  std::vector<std::vector<float>> costs{r.finite_floats(l.cost, false)};
  while (s.has(nth_cost_key(l, costs.size()))) costs.push_back(r.finite_floats(nth_cost_key(l, costs.size()), false));
  a.num_costs = costs.size();
  a.cost = huge_vector<float>(a.size * a.num_costs);
  for (size_t i = 0; i < a.size; ++i)
    for (size_t k = 0; k < a.num_costs; ++k) {
      if (!(costs[k][i] >= 0.0f && costs[k][i] <= 1.0f))
        throw r.fail(nth_cost_key(l, k), "row " + std::to_string(i) + " is " + std::to_string(costs[k][i]) + ", outside [0, 1] (the shards' costs are in [0, 1])");
      a.cost[i * a.num_costs + k] = costs[k][i];
    }
  if (l.done.empty() || (s.has(l.terminal) && s.has(l.timeout))) {
    a.terminal = r.flags(l.terminal);
    a.timeout = r.flags(l.timeout);
    f.episode_ends = l.terminal + " | " + l.timeout;
    if (!l.done.empty()) {
      const std::vector<uint8_t> done = r.flags(l.done);
      for (size_t i = 0; i < a.size; ++i)
        if (done[i] != (a.terminal[i] | a.timeout[i]))
          throw r.fail(l.done, "row " + std::to_string(i) + " disagrees with '" + l.terminal + "' | '" + l.timeout + "'");
    }
  } else {
    const std::vector<uint8_t> done = r.flags(l.done);
    a.terminal.assign(a.size, 0);
    a.timeout.assign(a.size, 0);
    uint32_t length = 0;
    for (size_t i = 0; i < a.size; ++i) {
      ++length;
      if (!done[i]) continue;
      (episode_steps > 0 && length == episode_steps ? a.timeout : a.terminal)[i] = 1;
      length = 0;
    }
    f.episode_ends = episode_steps > 0 ? l.done + ", a timeout after " + std::to_string(episode_steps) + " steps, else a terminal"
                                       : l.done + ", every one a terminal (pass --episode-steps to mark timeouts)";
  }
  if (!(a.terminal[a.size - 1] || a.timeout[a.size - 1])) {
    size_t start = a.size - 1;
    while (start > 0 && !(a.terminal[start - 1] || a.timeout[start - 1])) --start;
    throw Error(s.path() + ": the last episode (rows " + std::to_string(start) + " to " + std::to_string(a.size - 1) + ") never ends: no " +
                (l.done.empty() ? l.terminal + " or " + l.timeout : l.done) + " at row " + std::to_string(a.size - 1));
  }
  // Episode ids: ours when the file has them (they must increase episode by episode), else 0, 1, 2, ...
  const bool has_ids = s.has(l.episode_id);
  a.episode_id = has_ids ? r.integers(l.episode_id) : huge_vector<uint64_t>(a.size);
  a.step = huge_vector<uint32_t>(a.size);
  a.max_cost = huge_vector<float>(a.size * a.num_costs);
  a.cost_increment = huge_vector<float>(a.size * a.num_costs);
  a.next_max_cost = huge_vector<float>(a.size * a.num_costs);
  MaxCostTracker tracker(a.num_costs);
  uint64_t episode = 0;
  uint32_t t = 0;
  for (size_t i = 0; i < a.size; ++i) {
    const size_t k = a.num_costs;
    if (t == 0 && has_ids && i > 0 && a.episode_id[i] <= a.episode_id[i - 1])
      throw r.fail(l.episode_id, "row " + std::to_string(i) + " starts an episode with id " + std::to_string(a.episode_id[i]) + ", not above the previous " +
                                     std::to_string(a.episode_id[i - 1]));
    if (t > 0 && has_ids && a.episode_id[i] != a.episode_id[i - 1])
      throw r.fail(l.episode_id, "row " + std::to_string(i) + " changes the id within an episode (no terminal or timeout before it)");
    if (!has_ids) a.episode_id[i] = episode;
    if (t > 0 && std::memcmp(a.obs.data() + i * a.obs_dim, a.next_obs.data() + (i - 1) * a.obs_dim, a.obs_dim * sizeof(float)) != 0)  // bit for bit, as the shards
      throw r.fail(l.next_obs, "row " + std::to_string(i - 1) + " differs from '" + l.obs + "' row " + std::to_string(i) +
                                   " within one episode (the shards require next_obs[t] == obs[t + 1])");
    a.step[i] = t;
    std::copy(tracker.max_cost().begin(), tracker.max_cost().end(), a.max_cost.begin() + i * k);
    tracker.step(a.cost.data() + i * k, a.cost_increment.data() + i * k);
    std::copy(tracker.max_cost().begin(), tracker.max_cost().end(), a.next_max_cost.begin() + i * k);
    if (a.terminal[i] || a.timeout[i]) {
      tracker.reset();
      ++episode;
      t = 0;
    } else {
      ++t;
    }
  }
  f.header_text = s.text(kHeaderKey);
  return f;
}

// The header for an import: the file's own (our export) or one built for --task.
ShardHeader import_header(const Foreign& f, const ImportOptions& o, bool* from_file) {
  const TransitionArrays& a = f.arrays;
  ShardHeader h;
  *from_file = !f.header_text.empty();
  if (*from_file) {
    if (!google::protobuf::TextFormat::ParseFromString(f.header_text, &h)) throw Error(o.input + ": attribute " + std::string(kHeaderKey) + " is not a shard header");
    if (!o.task.empty() && o.task != h.task())
      throw Error("--task " + o.task + " differs from the task '" + h.task() + "' in " + o.input + "'s " + kHeaderKey);
    for (const auto& [name, got, want] : {std::tuple{"obs_dim", a.obs_dim, size_t{h.obs_dim()}}, {"action_dim", a.action_dim, size_t{h.action_dim()}},
                                          {"num_costs", a.num_costs, size_t{h.num_costs()}}})
      if (got != want)
        throw Error(o.input + ": the arrays have " + name + " " + std::to_string(got) + " but " + kHeaderKey + " says " + std::to_string(want));
    h.clear_created_unix_seconds();
    h.clear_format_version();
    return h;
  }
  if (o.task.empty())
    throw Error("--task: " + o.input + " carries no POCE header; name its task (one of ours to evaluate policies in the simulator, any other name for offline metrics only)");
  h.set_task(o.task);
  if (envs::is_task(o.task)) {
    const envs::TaskSpec spec = envs::task_spec(o.task);
    if (spec.obs_dim() != a.obs_dim || spec.action_dim() != a.action_dim || spec.num_costs() != a.num_costs)
      throw Error("--task " + o.task + ": the task has " + std::to_string(spec.obs_dim()) + " observations, " + std::to_string(spec.action_dim()) + " actions and " +
                  std::to_string(spec.num_costs()) + " costs, " + o.input + " has " + std::to_string(a.obs_dim) + ", " + std::to_string(a.action_dim) + " and " +
                  std::to_string(a.num_costs));
    envs::describe_task(spec, h);
  } else {
    for (size_t j = 0; j < a.obs_dim; ++j) h.add_obs_names("obs_" + std::to_string(j));
    for (size_t j = 0; j < a.action_dim; ++j) h.add_action_names("action_" + std::to_string(j));
    for (size_t k = 0; k < a.num_costs; ++k) h.add_cost_names(k == 0 ? "cost" : "cost_" + std::to_string(k));
  }
  h.set_obs_dim(a.obs_dim);
  h.set_action_dim(a.action_dim);
  h.set_num_costs(a.num_costs);
  for (size_t k = 0; k < a.num_costs; ++k) h.add_cost_limits(o.statewise_limit);
  (*h.mutable_provenance())["phi"] = "unknown (imported; the header's phi 0 means nothing)";
  return h;
}

}  // namespace

Format parse_format(const std::string& name) {
  if (name == "dsrl") return Format::kDsrl;
  if (name == "omnisafe") return Format::kOmnisafe;
  throw Error("--format: unknown format '" + name + "' (known: dsrl, omnisafe)");
}

std::string sha256_file(const std::string& path) {
  FilePtr file(std::fopen(path.c_str(), "rb"));
  if (!file) throw Error(path + ": cannot open for reading");
  std::unique_ptr<EVP_MD_CTX, void (*)(EVP_MD_CTX*)> ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr);
  std::vector<unsigned char> buffer(1 << 20);
  size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), file.get())) > 0) EVP_DigestUpdate(ctx.get(), buffer.data(), n);
  if (std::ferror(file.get())) throw Error(path + ": read error");
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_DigestFinal_ex(ctx.get(), digest, &length);
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned int i = 0; i < length; ++i) (out += hex[digest[i] >> 4]) += hex[digest[i] & 15];
  return out;
}

ExportSummary export_dataset(const std::string& input, Format format, const std::string& out) {
  const Layout& l = layout_of(format);
  auto [header, a] = load_path(input);
  if (a.size == 0) throw Error(input + ": no transitions to export");
  const size_t n = a.size, k = a.num_costs;
  auto sink = format == Format::kDsrl ? create_hdf5(out) : create_npz(out, header.created_unix_seconds());
  const Shape scalar{n, l.column_scalars ? size_t{1} : size_t{0}}, costs{n, k};
  std::deque<std::vector<float>> columns;  // what the sink reads until commit()
  sink->add_floats(l.obs, a.obs.data(), {n, a.obs_dim});
  sink->add_floats(l.next_obs, a.next_obs.data(), {n, a.obs_dim});
  sink->add_floats(l.action, a.action.data(), {n, a.action_dim});
  sink->add_floats(l.reward, a.reward.data(), scalar);
  for (size_t j = 0; j < k; ++j) sink->add_floats(nth_cost_key(l, j), columns.emplace_back(column(a.cost, k, j)).data(), scalar);
  if (format == Format::kOmnisafe) {  // OmniSafe's float32 done, terminal or truncated
    std::vector<float>& done = columns.emplace_back(n);
    for (size_t i = 0; i < n; ++i) done[i] = a.terminal[i] || a.timeout[i];
    sink->add_floats(l.done, done.data(), scalar);
  }
  sink->add_flags(l.terminal, a.terminal.data(), scalar);
  sink->add_flags(l.timeout, a.timeout.data(), scalar);
  sink->add_floats(l.max_cost, a.max_cost.data(), costs);
  sink->add_floats(l.next_max_cost, a.next_max_cost.data(), costs);
  sink->add_floats(l.increment, a.cost_increment.data(), costs);
  sink->add_integers(l.episode_id, a.episode_id.data(), {n, 0});
  const std::vector<uint64_t> steps(a.step.begin(), a.step.end());
  sink->add_integers(l.step, steps.data(), {n, 0});
  header.clear_shard_index();
  header.clear_shard_count();
  std::string text;
  google::protobuf::TextFormat::PrintToString(header, &text);
  sink->add_text(kHeaderKey, text);
  sink->commit();
  ExportSummary summary;
  summary.transitions = n;
  for (size_t i = 0; i < n; ++i) summary.episodes += a.terminal[i] || a.timeout[i];
  return summary;
}

ImportSummary import_dataset(const ImportOptions& o) {
  if (o.out.empty()) throw Error("--out: no dataset directory given");
  if (fs::exists(o.out) && !o.force) throw Error(o.out + ": already exists (pass --force to replace it)");
  if (o.shards == 0) throw Error("--shards must be at least 1");
  const Layout& l = layout_of(o.format);
  const auto source = o.format == Format::kDsrl ? open_hdf5(o.input) : open_npz(o.input);
  Foreign f = read_foreign(*source, l, o.episode_steps);
  ImportSummary summary;
  ShardHeader header = import_header(f, o, &summary.header_from_file);
  const TransitionArrays& a = f.arrays;
  summary.transitions = a.size;
  std::vector<size_t> episode_end;  // one past each episode's last row
  for (size_t row = 0; row < a.size; ++row)
    if (a.terminal[row] || a.timeout[row]) episode_end.push_back(row + 1);
  summary.episodes = episode_end.size();
  if (o.shards > summary.episodes)
    throw Error("--shards " + std::to_string(o.shards) + " exceeds the " + std::to_string(summary.episodes) + " episodes of " + o.input);
  summary.binary_costs = std::all_of(a.cost.begin(), a.cost.end(), [](float c) { return c == 0.0f || c == 1.0f; });
  summary.task = header.task();
  auto& provenance = *header.mutable_provenance();
  provenance["source_file"] = fs::absolute(o.input).string();
  provenance["source_sha256"] = sha256_file(o.input);
  provenance["source_format"] = l.name;
  provenance["episode_ends"] = f.episode_ends;
  provenance["cost_values"] = summary.binary_costs
                                  ? "binary {0, 1}: the state-wise cost is the indicator itself, so M becomes 1 at the first costly step"
                                  : "continuous";
  header.set_shard_count(o.shards);

  // Shard s holds episodes [s E / S, (s + 1) E / S), in order; shards are written in parallel.
  auto shard_begin = [&](size_t s) {
    const size_t e = s * episode_end.size() / o.shards;
    return e == 0 ? size_t{0} : episode_end[e - 1];
  };
  write_dataset_atomically(o.out, o.force, [&](const std::string& tmp) {
    parallel_for(o.shards, [&](size_t s) {
      ShardHeader shard_header = header;
      shard_header.set_shard_index(static_cast<uint32_t>(s));
      ShardWriter writer((fs::path(tmp) / shard_file_name(static_cast<uint32_t>(s), o.shards)).string(), shard_header);
      for (size_t row = shard_begin(s); row < shard_begin(s + 1); ++row) writer.add(a.row(row));
      writer.close();
    });
  });
  return summary;
}

}  // namespace poce::interop
