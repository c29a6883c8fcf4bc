#include "shared/shard.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>

#include "shared/crc32c.h"
#include "shared/huge_pages.h"

namespace poce {
namespace {

constexpr float kAugmentationTolerance = 1e-5f;

template <typename Repeated>
std::string check_size(const char* field, const Repeated& values, size_t expected) {
  if (static_cast<size_t>(values.size()) == expected) return {};
  return std::string("field '") + field + "' has " + std::to_string(values.size()) + " values, expected " +
         std::to_string(expected);
}

// Column j of each row within [low[j], high[j]] (NaN is caught by check_finite first), a
// branch-free pass first; `range` names the bounds in the message.
std::string check_within(const char* field, const google::protobuf::RepeatedField<float>& values, size_t dim, const float* low,
                         const float* high, const char* range) {
  if (dim == 0) return {};
  const float* v = values.data();
  const size_t rows = static_cast<size_t>(values.size()) / dim;  // a wrong size is reported before this
  uint32_t outside = 0;
  for (size_t r = 0; r < rows; ++r, v += dim)
    for (size_t j = 0; j < dim; ++j) outside |= static_cast<uint32_t>(v[j] < low[j]) | static_cast<uint32_t>(v[j] > high[j]);
  if (!outside) return {};
  v = values.data();
  for (int i = 0; i < values.size(); ++i) {
    const size_t j = static_cast<size_t>(i) % dim;
    if (v[i] < low[j] || v[i] > high[j]) {
      char value[128];
      std::snprintf(value, sizeof value, "%g, outside %s[%g, %g]", v[i], range, low[j], high[j]);
      return std::string("field '") + field + "' row " + std::to_string(i / dim) + " column " + std::to_string(j) + " is " + value;
    }
  }
  return {};
}

std::string check_finite(const char* field, const google::protobuf::RepeatedField<float>& values, size_t dim) {
  // A branch-free pass the compiler vectorizes; the slow search runs only on failure.
  const float* v = values.data();
  uint32_t any_special = 0;
  for (int i = 0; i < values.size(); ++i) {
    uint32_t bits;
    std::memcpy(&bits, v + i, 4);
    any_special |= static_cast<uint32_t>((bits & 0x7f800000u) == 0x7f800000u);
  }
  if (!any_special) return {};
  for (int i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i]))
      return std::string("field '") + field + "' row " + std::to_string(i / dim) + " column " +
             std::to_string(i % dim) + " is " + (std::isnan(values[i]) ? "NaN" : "infinite");
  }
  return {};
}

int64_t creation_time() {
  // Reproducible-builds convention: a fixed time makes identical inputs give identical files.
  if (const char* fixed = std::getenv("SOURCE_DATE_EPOCH")) return std::strtoll(fixed, nullptr, 10);
  return std::chrono::duration_cast<std::chrono::seconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// Deterministic: map fields (task parameters, provenance) in key order, so equal inputs
// give equal bytes in every process.
void serialize_record(const shard::ShardRecord& record, std::string* out) {
  out->clear();
  google::protobuf::io::StringOutputStream stream(out);
  google::protobuf::io::CodedOutputStream coded(&stream);
  coded.SetSerializationDeterministic(true);
  if (!record.SerializeToCodedStream(&coded)) throw Error("cannot serialize a shard record");
}

}  // namespace

void check_header(const ShardHeader& h, const std::string& where) {
  auto fail = [&](const std::string& what) { throw Error(where + ": header: " + what); };
  if (h.format_version() != kFormatVersion)
    fail("format_version " + std::to_string(h.format_version()) + ", this reader reads version " +
         std::to_string(kFormatVersion));
  if (h.task().empty()) fail("task is empty");
  if (h.obs_dim() == 0) fail("obs_dim is 0");
  if (h.action_dim() == 0) fail("action_dim is 0");
  if (h.num_costs() == 0) fail("num_costs is 0");
  if (static_cast<uint32_t>(h.obs_names_size()) != h.obs_dim())
    fail("obs_names has " + std::to_string(h.obs_names_size()) + " names for obs_dim " + std::to_string(h.obs_dim()));
  if (static_cast<uint32_t>(h.action_names_size()) != h.action_dim())
    fail("action_names has " + std::to_string(h.action_names_size()) + " names for action_dim " +
         std::to_string(h.action_dim()));
  if (static_cast<uint32_t>(h.cost_names_size()) != h.num_costs())
    fail("cost_names has " + std::to_string(h.cost_names_size()) + " names for num_costs " +
         std::to_string(h.num_costs()));
  if (static_cast<uint32_t>(h.cost_limits_size()) != h.num_costs())
    fail("cost_limits has " + std::to_string(h.cost_limits_size()) + " values for num_costs " +
         std::to_string(h.num_costs()));
  for (float limit : h.cost_limits())
    if (!std::isfinite(limit)) fail("cost_limits holds a non-finite value");
  if (!(h.phi() >= 0.0 && h.phi() <= 1.0)) fail("phi " + std::to_string(h.phi()) + " is outside [0, 1]");
  if (h.action_low_size() || h.action_high_size()) {
    if (static_cast<uint32_t>(h.action_low_size()) != h.action_dim() || static_cast<uint32_t>(h.action_high_size()) != h.action_dim())
      fail("action_low and action_high have " + std::to_string(h.action_low_size()) + " and " + std::to_string(h.action_high_size()) +
           " values for action_dim " + std::to_string(h.action_dim()));
    for (uint32_t j = 0; j < h.action_dim(); ++j)
      if (!(std::isfinite(h.action_low(j)) && std::isfinite(h.action_high(j)) && h.action_low(j) <= h.action_high(j)))
        fail("action range of action " + std::to_string(j) + " is not a finite interval");
  }
  if (h.shard_count() == 0 || h.shard_index() >= h.shard_count())
    fail("shard_index " + std::to_string(h.shard_index()) + " is not below shard_count " +
         std::to_string(h.shard_count()));
}

std::string BlockChecker::check(const TransitionBlock& b) {
  const size_t n = b.count(), od = header_.obs_dim(), ad = header_.action_dim(), k = header_.num_costs();
  if (n == 0) return "block with count 0";
  for (const std::string& error :
       {check_size("obs", b.obs(), n * od), check_size("max_cost", b.max_cost(), n * k),
        check_size("action", b.action(), n * ad), check_size("reward", b.reward(), n),
        check_size("cost", b.cost(), n * k), check_size("cost_increment", b.cost_increment(), n * k),
        check_size("next_obs", b.next_obs(), n * od), check_size("next_max_cost", b.next_max_cost(), n * k),
        check_size("terminal", b.terminal(), n), check_size("timeout", b.timeout(), n),
        check_size("episode_id", b.episode_id(), n), check_size("step", b.step(), n),
        check_finite("obs", b.obs(), od), check_finite("max_cost", b.max_cost(), k),
        check_finite("action", b.action(), ad), check_finite("reward", b.reward(), 1),
        check_finite("cost", b.cost(), k), check_finite("cost_increment", b.cost_increment(), k),
        check_finite("next_obs", b.next_obs(), od), check_finite("next_max_cost", b.next_max_cost(), k),
        check_within("cost", b.cost(), k, zeros_.data(), ones_.data(), ""),
        header_.action_low_size() ? check_within("action", b.action(), ad, header_.action_low().data(), header_.action_high().data(),
                                                 "the header's action range ")
                                  : std::string()})
    if (!error.empty()) return error;
  if (cost_sum_.empty()) {
    cost_sum_.assign(k, 0.0);
    next_max_cost_.assign(k, 0.0f);
    next_obs_.assign(od, 0.0f);
  }
  for (size_t i = 0; i < n; ++i) {
    auto row = [&] {  // built only for a message
      return "row " + std::to_string(i) + " (episode " + std::to_string(b.episode_id(i)) + ", step " +
             std::to_string(b.step(i)) + "): ";
    };
    const float* m = b.max_cost().data() + i * k;
    const float* c = b.cost().data() + i * k;
    const float* d = b.cost_increment().data() + i * k;
    const float* m_next = b.next_max_cost().data() + i * k;
    if (!in_episode_) {
      if (b.step(i) != 0) return row() + "an episode must start at step 0";
      if (episodes_ > 0 && b.episode_id(i) <= episode_id_) return row() + "episode ids must increase within a shard";
      if (b.episode_id(i) < first_id_ || b.episode_id(i) >= end_id_)
        return row() + "episode id outside this shard's range [" + std::to_string(first_id_) + ", " + std::to_string(end_id_) +
               ") (shard i of K in a dataset of N episodes holds ids [iN/K, (i+1)N/K))";
      for (size_t j = 0; j < k; ++j)
        if (m[j] != 0.0f) return row() + "max_cost must be 0 at an episode start";
      in_episode_ = true;
      episode_id_ = b.episode_id(i);
      if (episodes_ == 0) first_episode_id_ = episode_id_;
      ++episodes_;
    } else {
      if (b.episode_id(i) != episode_id_)
        return row() + "episode " + std::to_string(episode_id_) + " changed without a terminal or timeout";
      if (b.step(i) != step_ + 1) return row() + "step does not follow step " + std::to_string(step_);
      const float* previous_next_obs = i == 0 ? next_obs_.data() : b.next_obs().data() + (i - 1) * od;
      if (std::memcmp(previous_next_obs, b.obs().data() + i * od, od * sizeof(float)) != 0)  // bit for bit: the same values copied
        return row() + "obs differs from the previous row's next_obs (next_obs[t] must equal obs[t + 1] within an episode)";
      for (size_t j = 0; j < k; ++j)
        if (std::fabs(m[j] - next_max_cost_[j]) > kAugmentationTolerance)
          return row() + "max_cost differs from the previous next_max_cost";
    }
    for (size_t j = 0; j < k; ++j) {
      if (std::fabs(d[j] - std::max(c[j] - m[j], 0.0f)) > kAugmentationTolerance)
        return row() + "cost_increment is not max(cost - max_cost, 0) for cost " + std::to_string(j);
      if (std::fabs(m_next[j] - (m[j] + d[j])) > kAugmentationTolerance)
        return row() + "next_max_cost is not max_cost + cost_increment for cost " + std::to_string(j);
      next_max_cost_[j] = m_next[j];
      cost_sum_[j] += c[j];
    }
    step_ = b.step(i);
    reward_sum_ += b.reward(i);
    if (b.terminal(i) || b.timeout(i)) in_episode_ = false;
  }
  std::copy_n(b.next_obs().data() + (n - 1) * od, od, next_obs_.begin());  // for the next block's first row
  transitions_ += n;
  ++blocks_;
  return {};
}

ShardFooter BlockChecker::totals() const {
  ShardFooter footer;
  footer.set_transitions(transitions_);
  footer.set_episodes(episodes_);
  footer.set_blocks(blocks_);
  footer.set_reward_sum(reward_sum_);
  for (size_t j = 0; j < header_.num_costs(); ++j) footer.add_cost_sum(j < cost_sum_.size() ? cost_sum_[j] : 0.0);
  return footer;
}

std::string BlockChecker::check_end(const ShardFooter& f) const {
  if (in_episode_) return "episode " + std::to_string(episode_id_) + " does not end (no terminal or timeout)";
  const ShardFooter t = totals();
  auto mismatch = [](const char* field, auto got, auto expected) {
    return std::string("footer ") + field + " is " + std::to_string(got) + " but the records hold " +
           std::to_string(expected);
  };
  if (f.transitions() != t.transitions()) return mismatch("transitions", f.transitions(), t.transitions());
  if (f.episodes() != t.episodes()) return mismatch("episodes", f.episodes(), t.episodes());
  if (f.blocks() != t.blocks()) return mismatch("blocks", f.blocks(), t.blocks());
  if (f.reward_sum() != t.reward_sum()) return mismatch("reward_sum", f.reward_sum(), t.reward_sum());
  if (f.cost_sum_size() != t.cost_sum_size()) return mismatch("cost_sum count", f.cost_sum_size(), t.cost_sum_size());
  for (int j = 0; j < t.cost_sum_size(); ++j)
    if (f.cost_sum(j) != t.cost_sum(j)) return mismatch("cost_sum", f.cost_sum(j), t.cost_sum(j));
  return {};
}

ShardWriter::ShardWriter(std::string path, ShardHeader header, uint32_t block_size)
    : header_(std::move(header)), block_size_(block_size), writer_(path) {
  if (block_size_ == 0) throw Error(path + ": block size must be positive");
  if (header_.format_version() == 0) header_.set_format_version(kFormatVersion);
  if (header_.created_unix_seconds() == 0) header_.set_created_unix_seconds(creation_time());
  check_header(header_, path);
  checker_ = std::make_unique<BlockChecker>(header_);
  *record_.mutable_header() = header_;
  serialize_record(record_, &payload_);
  writer_.write(payload_);
  record_.mutable_block();  // the block stays the active field; Clear() keeps its capacity
}

ShardWriter::~ShardWriter() = default;

void ShardWriter::add(const TransitionView& t) {
  auto expect = [&](const char* field, size_t got, size_t want) {
    if (got != want)
      throw Error(writer_.path() + ": transition " + std::to_string(added_) + ": field '" + field + "' has " +
                  std::to_string(got) + " values, expected " + std::to_string(want));
  };
  const size_t od = header_.obs_dim(), ad = header_.action_dim(), k = header_.num_costs();
  expect("obs", t.obs.size(), od);
  expect("next_obs", t.next_obs.size(), od);
  expect("action", t.action.size(), ad);
  expect("max_cost", t.max_cost.size(), k);
  expect("cost", t.cost.size(), k);
  expect("cost_increment", t.cost_increment.size(), k);
  expect("next_max_cost", t.next_max_cost.size(), k);
  TransitionBlock* b = record_.mutable_block();
  b->mutable_obs()->Add(t.obs.begin(), t.obs.end());
  b->mutable_max_cost()->Add(t.max_cost.begin(), t.max_cost.end());
  b->mutable_action()->Add(t.action.begin(), t.action.end());
  b->add_reward(t.reward);
  b->mutable_cost()->Add(t.cost.begin(), t.cost.end());
  b->mutable_cost_increment()->Add(t.cost_increment.begin(), t.cost_increment.end());
  b->mutable_next_obs()->Add(t.next_obs.begin(), t.next_obs.end());
  b->mutable_next_max_cost()->Add(t.next_max_cost.begin(), t.next_max_cost.end());
  b->add_terminal(t.terminal);
  b->add_timeout(t.timeout);
  b->add_episode_id(t.episode_id);
  b->add_step(t.step);
  b->set_count(b->count() + 1);
  ++added_;
  if (b->count() == block_size_) flush_block();
}

void ShardWriter::flush_block() {
  TransitionBlock* b = record_.mutable_block();
  if (b->count() == 0) return;
  const std::string problem = checker_->check(*b);
  if (!problem.empty())
    throw Error(writer_.path() + ": block starting at transition " + std::to_string(added_ - b->count()) + ": " +
                problem);
  serialize_record(record_, &payload_);
  writer_.write(payload_);
  b->Clear();
}

ShardEntry ShardWriter::close() {
  flush_block();
  const ShardFooter footer = checker_->totals();
  const std::string problem = checker_->check_end(footer);
  if (!problem.empty()) throw Error(writer_.path() + ": cannot close: " + problem);
  shard::ShardRecord end;
  *end.mutable_footer() = footer;
  serialize_record(end, &payload_);
  writer_.write(payload_);
  writer_.commit();
  ShardEntry entry;
  entry.set_file(std::filesystem::path(writer_.path()).filename().string());
  entry.set_size_bytes(writer_.bytes_written());
  entry.set_transitions(footer.transitions());
  entry.set_episodes(footer.episodes());
  entry.set_crc32c(writer_.file_crc());
  entry.set_shard_index(header_.shard_index());
  return entry;
}

ShardReader::ShardReader(std::string path) : reader_(std::move(path)) {
  if (!reader_.next(&payload_))
    throw Error(reader_.path() + ": byte " + std::to_string(kPreambleBytes) + ": truncated: the file ends before its header");
  const shard::ShardRecord& record = parse_payload();
  if (!record.has_header()) throw reader_.error("the first record is not a header");
  header_ = record.header();
  if (header_.format_version() != reader_.version())
    throw reader_.error("header format_version " + std::to_string(header_.format_version()) +
                        " differs from the file's version " + std::to_string(reader_.version()));
  check_header(header_, reader_.path());
  checker_ = std::make_unique<BlockChecker>(header_);
}

const shard::ShardRecord& ShardReader::parse_payload() {
  // Parsed fields take a little more than their packed bytes; reusing one block keeps it warm.
  const size_t needed = payload_.size() + payload_.size() / 4 + 65536;
  if (!arena_ || arena_memory_size_ < needed) {
    arena_.reset();
    arena_memory_size_ = std::max(needed, 2 * arena_memory_size_);
    arena_memory_.reset(new char[arena_memory_size_]);
    google::protobuf::ArenaOptions options;
    options.initial_block = arena_memory_.get();
    options.initial_block_size = arena_memory_size_;
    arena_ = std::make_unique<google::protobuf::Arena>(options);
  } else {
    arena_->Reset();
  }
  auto* record = google::protobuf::Arena::CreateMessage<shard::ShardRecord>(arena_.get());
  if (!record->ParseFromArray(payload_.data(), static_cast<int>(payload_.size()))) throw reader_.error("record does not parse as a ShardRecord");
  return *record;
}

const TransitionBlock* ShardReader::next_block() {
  if (done_) return nullptr;
  if (!reader_.next(&payload_)) throw reader_.error("truncated: the file ends without a footer");
  const shard::ShardRecord& record = parse_payload();
  if (record.has_block()) {
    const std::string problem = checker_->check(record.block());
    if (!problem.empty()) throw reader_.error(problem);
    return &record.block();
  }
  if (record.has_footer()) {
    footer_ = record.footer();
    const std::string problem = checker_->check_end(footer_);
    if (!problem.empty()) throw reader_.error(problem);
    std::string_view trailing;
    if (reader_.next(&trailing)) throw reader_.error("a record follows the footer");
    done_ = true;
    return nullptr;
  }
  throw reader_.error(record.has_header() ? "a second header" : "record of unknown kind");
}

void TransitionArrays::reserve(size_t n) {
  reserve_huge(obs, n * obs_dim);
  reserve_huge(next_obs, n * obs_dim);
  reserve_huge(action, n * action_dim);
  for (auto* v : {&max_cost, &cost, &cost_increment, &next_max_cost}) reserve_huge(*v, n * num_costs);
  reserve_huge(reward, n);
  reserve_huge(terminal, n);
  reserve_huge(timeout, n);
  reserve_huge(episode_id, n);
  reserve_huge(step, n);
}

void TransitionArrays::append(const TransitionBlock& b) {
  auto put = [](auto& dst, const auto& src) { dst.insert(dst.end(), src.begin(), src.end()); };
  put(obs, b.obs());
  put(max_cost, b.max_cost());
  put(action, b.action());
  put(reward, b.reward());
  put(cost, b.cost());
  put(cost_increment, b.cost_increment());
  put(next_obs, b.next_obs());
  put(next_max_cost, b.next_max_cost());
  put(terminal, b.terminal());
  put(timeout, b.timeout());
  put(episode_id, b.episode_id());
  put(step, b.step());
  size += b.count();
}

void TransitionArrays::resize(size_t n) {
  obs = huge_vector<float>(n * obs_dim);
  next_obs = huge_vector<float>(n * obs_dim);
  action = huge_vector<float>(n * action_dim);
  for (auto* v : {&max_cost, &cost, &cost_increment, &next_max_cost}) *v = huge_vector<float>(n * num_costs);
  reward = huge_vector<float>(n);
  terminal = huge_vector<uint8_t>(n);
  timeout = huge_vector<uint8_t>(n);
  episode_id = huge_vector<uint64_t>(n);
  step = huge_vector<uint32_t>(n);
  size = n;
}

void TransitionArrays::put(size_t at, const TransitionBlock& b) {
  if (at + b.count() > size) throw Error("a block of " + std::to_string(b.count()) + " transitions at row " + std::to_string(at) + " overruns " + std::to_string(size) + " rows");
  auto copy_in = [](auto& dst, const auto& src, size_t row, size_t width) { std::copy(src.begin(), src.end(), dst.begin() + row * width); };
  copy_in(obs, b.obs(), at, obs_dim);
  copy_in(max_cost, b.max_cost(), at, num_costs);
  copy_in(action, b.action(), at, action_dim);
  copy_in(reward, b.reward(), at, 1);
  copy_in(cost, b.cost(), at, num_costs);
  copy_in(cost_increment, b.cost_increment(), at, num_costs);
  copy_in(next_obs, b.next_obs(), at, obs_dim);
  copy_in(next_max_cost, b.next_max_cost(), at, num_costs);
  copy_in(terminal, b.terminal(), at, 1);
  copy_in(timeout, b.timeout(), at, 1);
  copy_in(episode_id, b.episode_id(), at, 1);
  copy_in(step, b.step(), at, 1);
}

TransitionView TransitionArrays::row(size_t i) const {
  TransitionView t;
  t.obs = {obs.data() + i * obs_dim, obs_dim};
  t.max_cost = {max_cost.data() + i * num_costs, num_costs};
  t.action = {action.data() + i * action_dim, action_dim};
  t.reward = reward[i];
  t.cost = {cost.data() + i * num_costs, num_costs};
  t.cost_increment = {cost_increment.data() + i * num_costs, num_costs};
  t.next_obs = {next_obs.data() + i * obs_dim, obs_dim};
  t.next_max_cost = {next_max_cost.data() + i * num_costs, num_costs};
  t.terminal = terminal[i];
  t.timeout = timeout[i];
  t.episode_id = episode_id[i];
  t.step = step[i];
  return t;
}

std::vector<std::pair<std::string, uint32_t>> column_digests(const TransitionArrays& a) {
  auto crc = [](const auto& v) { return crc32c(v.data(), v.size() * sizeof(v[0])); };
  return {{"obs", crc(a.obs)},
          {"max_cost", crc(a.max_cost)},
          {"action", crc(a.action)},
          {"reward", crc(a.reward)},
          {"cost", crc(a.cost)},
          {"cost_increment", crc(a.cost_increment)},
          {"next_obs", crc(a.next_obs)},
          {"next_max_cost", crc(a.next_max_cost)},
          {"terminal", crc(a.terminal)},
          {"timeout", crc(a.timeout)},
          {"episode_id", crc(a.episode_id)},
          {"step", crc(a.step)}};
}

TransitionArrays empty_arrays_for(const ShardHeader& header) {
  TransitionArrays arrays;
  arrays.obs_dim = header.obs_dim();
  arrays.action_dim = header.action_dim();
  arrays.num_costs = header.num_costs();
  return arrays;
}

size_t max_transitions_in(uint64_t file_size, const ShardHeader& h) {
  // Packed floats take 4 bytes each, so this bounds the count from above (by a few %).
  const uint64_t float_bytes = 4ull * (2 * h.obs_dim() + h.action_dim() + 1 + 4 * h.num_costs());
  return static_cast<size_t>(file_size / float_bytes);
}

LoadedShard load_shard(const std::string& path) {
  ShardReader reader(path);
  LoadedShard loaded;
  loaded.header = reader.header();
  loaded.data = empty_arrays_for(loaded.header);
  loaded.data.reserve(max_transitions_in(reader.file_size(), loaded.header));
  while (const TransitionBlock* block = reader.next_block()) loaded.data.append(*block);
  loaded.footer = reader.footer();
  return loaded;
}

}  // namespace poce
