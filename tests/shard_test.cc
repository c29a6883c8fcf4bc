#include "shared/shard.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/dynamic_message.h>

#include "shared/dataset.h"
#include "shared/dataset_stats.h"
#include "shared/max_cost.h"
#include "shared/synthetic_data.h"
#include "tests/shard_records.h"
#include "tests/test_util.h"

namespace poce {
namespace {

using testing::error_of;
using testing::read_bytes;
using testing::records_of;
using testing::write_records;
using testing::TempDir;
using testing::write_bytes;
using ::testing::HasSubstr;

ShardHeader two_cost_header() {
  SyntheticDataSpec spec;
  spec.obs_dim = 3;
  spec.num_costs = 2;
  spec.shards = 1;
  return synthetic_header(spec, 0);
}

// Three episodes of lengths 4, 7 (terminal) and 5 with two costs, every value distinct.
TransitionArrays handmade_transitions() {
  TransitionArrays a;
  a.obs_dim = 3;
  a.action_dim = 2;
  a.num_costs = 2;
  MaxCostTracker tracker(2);
  uint32_t lengths[] = {4, 7, 5};
  for (uint64_t episode = 0; episode < 3; ++episode) {
    tracker.reset();
    for (uint32_t t = 0; t < lengths[episode]; ++t) {
      const float base = static_cast<float>(a.size);
      for (int j = 0; j < 3; ++j) {
        a.obs.push_back(base + 0.1f * j);
        a.next_obs.push_back(base + 1 + 0.1f * j);
      }
      a.action.push_back(std::sin(base));
      a.action.push_back(std::cos(base));
      a.reward.push_back(0.5f * base);
      const float cost[2] = {std::fabs(std::sin(0.7f * base)), t == 2 ? 1.0f : 0.0f};
      float increment[2];
      a.max_cost.insert(a.max_cost.end(), tracker.max_cost().begin(), tracker.max_cost().end());
      tracker.step(cost, increment);
      a.cost.insert(a.cost.end(), cost, cost + 2);
      a.cost_increment.insert(a.cost_increment.end(), increment, increment + 2);
      a.next_max_cost.insert(a.next_max_cost.end(), tracker.max_cost().begin(), tracker.max_cost().end());
      const bool last = t + 1 == lengths[episode];
      a.terminal.push_back(last && episode == 1);
      a.timeout.push_back(last && episode != 1);
      a.episode_id.push_back(10 + episode * 3);
      a.step.push_back(t);
      ++a.size;
    }
  }
  return a;
}

ShardEntry write_handmade(const std::string& path, uint32_t block_size = 5) {
  const TransitionArrays a = handmade_transitions();
  ShardWriter writer(path, two_cost_header(), block_size);
  for (size_t i = 0; i < a.size; ++i) writer.add(a.row(i));
  return writer.close();
}

TEST(Shard, RoundTripsEveryFieldExactly) {
  TempDir dir;
  const ShardEntry entry = write_handmade(dir.file("a.shard"));
  const TransitionArrays expected = handmade_transitions();
  const LoadedShard loaded = load_shard(dir.file("a.shard"));
  const TransitionArrays& got = loaded.data;
  ASSERT_EQ(got.size, expected.size);
  EXPECT_EQ(got.obs, expected.obs);
  EXPECT_EQ(got.next_obs, expected.next_obs);
  EXPECT_EQ(got.action, expected.action);
  EXPECT_EQ(got.reward, expected.reward);
  EXPECT_EQ(got.cost, expected.cost);
  EXPECT_EQ(got.cost_increment, expected.cost_increment);
  EXPECT_EQ(got.max_cost, expected.max_cost);
  EXPECT_EQ(got.next_max_cost, expected.next_max_cost);
  EXPECT_EQ(got.terminal, expected.terminal);
  EXPECT_EQ(got.timeout, expected.timeout);
  EXPECT_EQ(got.episode_id, expected.episode_id);
  EXPECT_EQ(got.step, expected.step);
  EXPECT_EQ(loaded.footer.transitions(), 16u);
  EXPECT_EQ(loaded.footer.episodes(), 3u);
  EXPECT_EQ(loaded.footer.blocks(), 4u);  // 16 transitions in blocks of 5
  EXPECT_EQ(loaded.header.task(), "Synthetic");
  EXPECT_EQ(entry.transitions(), 16u);
  EXPECT_EQ(entry.size_bytes(), std::filesystem::file_size(dir.file("a.shard")));
  EXPECT_EQ(entry.crc32c(), file_crc32c(dir.file("a.shard")));
  ShardReader reader(dir.file("a.shard"));  // the reader's running whole-file CRC, payloads combined unread
  while (reader.next_block()) {
  }
  EXPECT_EQ(reader.file_crc(), entry.crc32c());
}

TEST(Shard, StreamingReaderYieldsBlocksOfTheWriterSize) {
  TempDir dir;
  write_handmade(dir.file("a.shard"), 5);
  ShardReader reader(dir.file("a.shard"));
  std::vector<uint32_t> counts;
  while (const TransitionBlock* b = reader.next_block()) counts.push_back(b->count());
  EXPECT_EQ(counts, (std::vector<uint32_t>{5, 5, 5, 1}));
  EXPECT_EQ(reader.next_block(), nullptr);
}

TEST(Shard, WriterShowsOnlyATemporaryFileUntilClosed) {
  TempDir dir;
  const TransitionArrays a = handmade_transitions();
  {
    ShardWriter writer(dir.file("a.shard"), two_cost_header(), 5);
    for (size_t i = 0; i < a.size; ++i) writer.add(a.row(i));
    EXPECT_FALSE(std::filesystem::exists(dir.file("a.shard")));
    EXPECT_TRUE(std::filesystem::exists(dir.file("a.shard.tmp")));
    writer.close();
    EXPECT_TRUE(std::filesystem::exists(dir.file("a.shard")));
    EXPECT_FALSE(std::filesystem::exists(dir.file("a.shard.tmp")));
  }
  {  // A writer abandoned mid-way (an exception, a crash unwinding) leaves nothing behind.
    ShardWriter writer(dir.file("b.shard"), two_cost_header(), 5);
    for (size_t i = 0; i < 7; ++i) writer.add(a.row(i));
  }
  EXPECT_FALSE(std::filesystem::exists(dir.file("b.shard")));
  EXPECT_FALSE(std::filesystem::exists(dir.file("b.shard.tmp")));
}

TEST(Shard, WriterRejectsBadTransitionsNamingTheField) {
  TempDir dir;
  const TransitionArrays a = handmade_transitions();
  {
    ShardWriter writer(dir.file("a.shard"), two_cost_header(), 4);
    TransitionView bad = a.row(0);
    bad.reward = std::nanf("");
    writer.add(bad);
    EXPECT_THAT(error_of([&] { writer.close(); }), HasSubstr("field 'reward' row 0 column 0 is NaN"));
  }
  {
    ShardWriter writer(dir.file("b.shard"), two_cost_header(), 4);
    TransitionView bad = a.row(0);
    bad.obs = bad.obs.subspan(1);
    EXPECT_THAT(error_of([&] { writer.add(bad); }), HasSubstr("field 'obs' has 2 values, expected 3"));
  }
  {
    ShardWriter writer(dir.file("c.shard"), two_cost_header(), 4);
    for (size_t i = 0; i < 3; ++i) writer.add(a.row(i));
    EXPECT_THAT(error_of([&] { writer.close(); }), HasSubstr("does not end"));
  }
  ShardHeader bad_header = two_cost_header();
  bad_header.set_phi(1.5);
  EXPECT_THAT(error_of([&] { ShardWriter(dir.file("d.shard"), bad_header); }), HasSubstr("phi"));
  EXPECT_FALSE(std::filesystem::exists(dir.file("a.shard")));
}

std::string read_error(const std::string& path) { return error_of([&] { load_shard(path); }); }

class DamagedShard : public ::testing::Test {
 protected:
  void SetUp() override {
    write_handmade(path_);
    bytes_ = read_bytes(path_);
    records_ = records_of(path_);
  }
  // The byte offset of record `index` in a file of `records` (the original's by default).
  size_t offset_of(size_t index, const std::vector<shard::ShardRecord>* records = nullptr) const {
    if (!records) records = &records_;
    size_t offset = kPreambleBytes;
    for (size_t i = 0; i < index; ++i) offset += kFrameOverhead + (*records)[i].ByteSizeLong();
    return offset;
  }
  std::string rewrite(const std::vector<shard::ShardRecord>& records) {
    write_records(bad_, records);
    return read_error(bad_);
  }
  TempDir dir_;
  std::string path_ = dir_.file("good.shard"), bad_ = dir_.file("bad.shard");
  std::string bytes_;
  std::vector<shard::ShardRecord> records_;
};

TEST_F(DamagedShard, EveryTruncationIsRejected) {
  for (size_t size = 0; size < bytes_.size(); ++size) {
    write_bytes(bad_, bytes_.substr(0, size));
    const std::string message = read_error(bad_);
    ASSERT_THAT(message, HasSubstr(bad_)) << "truncated to " << size;
    ASSERT_THAT(message, ::testing::AnyOf(HasSubstr("truncated"), HasSubstr("too short"))) << size;
  }
}

TEST_F(DamagedShard, EveryFlippedBitIsRejected) {
  for (size_t i = 0; i < bytes_.size(); ++i) {
    std::string damaged = bytes_;
    damaged[i] = static_cast<char>(damaged[i] ^ (1 << (i % 8)));
    write_bytes(bad_, damaged);
    ASSERT_THAT(read_error(bad_), HasSubstr(bad_)) << "bit flipped in byte " << i;
  }
}

TEST_F(DamagedShard, ErrorsNameTheRecordAndItsOffset) {
  std::string damaged = bytes_;
  const size_t block2 = offset_of(2);
  damaged[block2 + 40] ^= 0x10;
  write_bytes(bad_, damaged);
  EXPECT_THAT(read_error(bad_),
              HasSubstr(bad_ + ": record 2 at byte " + std::to_string(block2) + ": payload checksum mismatch"));
}

TEST_F(DamagedShard, WrongMagicOrVersion) {
  std::string damaged = bytes_;
  damaged[0] = 'X';
  write_bytes(bad_, damaged);
  EXPECT_THAT(read_error(bad_), HasSubstr("wrong magic"));
  damaged = bytes_;
  damaged[8] = 2;
  write_bytes(bad_, damaged);
  EXPECT_THAT(read_error(bad_), HasSubstr("format version 2, this reader reads version 1"));
}

TEST_F(DamagedShard, HeaderThatDoesNotMatchItsRecords) {
  auto records = records_;
  records[0].mutable_header()->set_obs_dim(4);
  records[0].mutable_header()->add_obs_names("extra");
  EXPECT_THAT(rewrite(records), HasSubstr("record 1 at byte " + std::to_string(offset_of(1, &records)) +
                                          ": field 'obs' has 15 values, expected 20"));
  records = records_;
  records[0].mutable_header()->set_format_version(2);
  EXPECT_THAT(rewrite(records), HasSubstr("header format_version 2 differs"));
  records = records_;
  records[0].mutable_header()->clear_cost_limits();
  EXPECT_THAT(rewrite(records), HasSubstr("header: cost_limits has 0 values"));
}

TEST_F(DamagedShard, NonFiniteValues) {
  auto records = records_;
  records[2].mutable_block()->set_reward(3, std::nanf(""));
  EXPECT_THAT(rewrite(records), HasSubstr("record 2 at byte " + std::to_string(offset_of(2)) +
                                          ": field 'reward' row 3 column 0 is NaN"));
  records = records_;
  records[1].mutable_block()->set_next_obs(4, INFINITY);
  EXPECT_THAT(rewrite(records), HasSubstr("field 'next_obs' row 1 column 1 is infinite"));
}

TEST_F(DamagedShard, InconsistentAugmentedState) {
  auto records = records_;
  records[1].mutable_block()->set_cost_increment(2, 0.25f);
  EXPECT_THAT(rewrite(records), HasSubstr("cost_increment is not max(cost - max_cost, 0)"));
  records = records_;
  records[1].mutable_block()->set_max_cost(0, 0.5f);
  EXPECT_THAT(rewrite(records), HasSubstr("max_cost must be 0 at an episode start"));
  records = records_;
  records[1].mutable_block()->set_step(2, 7);
  EXPECT_THAT(rewrite(records), HasSubstr("step does not follow step 1"));
}

TEST_F(DamagedShard, ContractPropertiesTheProtoStates) {
  auto records = records_;
  records[1].mutable_block()->set_obs(2 * 3, records[1].block().obs(2 * 3) + 1);  // row 2 continues row 1's episode (steps 1, 2)
  EXPECT_THAT(rewrite(records), HasSubstr("step 2): obs differs from the previous row's next_obs"));
  records = records_;
  records[1].mutable_block()->set_cost(0, 1.5f);
  EXPECT_THAT(rewrite(records), HasSubstr("field 'cost' row 0 column 0 is 1.5, outside [0, 1]"));
  records = records_;
  records[1].mutable_block()->set_cost(0, -0.25f);
  EXPECT_THAT(rewrite(records), HasSubstr("is -0.25, outside [0, 1]"));
}

// A header with the task's action range has every action checked against it (7 where the task
// acts in [-1, 1]); one without it (files from before the range) reads unchecked; a range that
// is no interval is refused.
TEST_F(DamagedShard, ActionsOutsideTheHeadersActionRange) {
  auto records = records_;
  const float action = records[1].block().action(0);
  auto* h = records[0].mutable_header();
  for (uint32_t j = 0; j < h->action_dim(); ++j) h->add_action_low(-1.0f), h->add_action_high(1.0f);
  ASSERT_LE(std::fabs(action), 1.0f);
  write_records(bad_, records);
  EXPECT_NO_THROW(load_shard(bad_));
  records[1].mutable_block()->set_action(0, 7.0f);
  EXPECT_THAT(rewrite(records), HasSubstr("field 'action' row 0 column 0 is 7, outside the header's action range [-1, 1]"));
  auto unchecked = records_;
  unchecked[1].mutable_block()->set_action(0, 7.0f);
  write_records(bad_, unchecked);
  EXPECT_NO_THROW(load_shard(bad_));
  records = records_;
  records[0].mutable_header()->add_action_low(1.0f);
  EXPECT_THAT(rewrite(records), HasSubstr("action_low and action_high have 1 and 0 values"));
  records = records_;
  for (uint32_t j = 0; j < records[0].header().action_dim(); ++j) records[0].mutable_header()->add_action_low(1.0f), records[0].mutable_header()->add_action_high(-1.0f);
  EXPECT_THAT(rewrite(records), HasSubstr("is not a finite interval"));
}

TEST_F(DamagedShard, FooterProblems) {
  auto records = records_;
  records.pop_back();
  EXPECT_THAT(rewrite(records), HasSubstr("ends without a footer"));
  records = records_;
  records.back().mutable_footer()->set_transitions(15);
  EXPECT_THAT(rewrite(records), HasSubstr("footer transitions is 15 but the records hold 16"));
  records = records_;
  records.back().mutable_footer()->set_reward_sum(0.0);
  EXPECT_THAT(rewrite(records), HasSubstr("footer reward_sum"));
  records = records_;
  records.push_back(records[1]);
  EXPECT_THAT(rewrite(records), HasSubstr("a record follows the footer"));
  records = records_;
  records.erase(records.begin() + 4);  // the last block, with the end of the last episode
  records.back().mutable_footer()->set_transitions(15);
  EXPECT_THAT(rewrite(records), HasSubstr("does not end"));
}

class DatasetDir : public ::testing::Test {
 protected:
  void SetUp() override {
    spec_.episodes = 6;
    spec_.episode_length = 30;
    spec_.shards = 3;
    spec_.num_costs = 2;
    write_synthetic_dataset(spec_, dir_.path().string());
  }
  std::string load_error() { return error_of([&] { load_dataset(dir_.path().string()); }); }
  SyntheticDataSpec spec_;
  TempDir dir_;
};

TEST_F(DatasetDir, LoadsEveryShardInManifestOrder) {
  const Dataset d = load_dataset(dir_.path().string());
  EXPECT_EQ(d.manifest.shards_size(), 3);
  EXPECT_EQ(d.data.size, 6u * 30u);
  EXPECT_EQ(d.data.obs.size(), d.data.size * spec_.obs_dim);
  for (size_t i = 0; i < d.data.size; ++i) ASSERT_EQ(d.data.episode_id[i], i / 30);
  EXPECT_THAT(verify_path(dir_.path().string()), HasSubstr("OK, 3 shards, 180 transitions, 6 episodes"));
}

TEST_F(DatasetDir, ManifestMustListExactlyTheShardsPresent) {
  const std::string extra = dir_.file("shard-00009-of-00003.shard");
  std::filesystem::copy_file(dir_.file(shard_file_name(0, 3)), extra);
  EXPECT_THAT(load_error(), HasSubstr(extra + ": missing from"));
  std::filesystem::remove(extra);
  std::filesystem::remove(dir_.file(shard_file_name(1, 3)));
  EXPECT_THAT(load_error(), HasSubstr("lists " + shard_file_name(1, 3) + ", which does not exist"));
  EXPECT_THAT(error_of([&] { write_manifest(dir_.path().string()); }), HasSubstr("2 shards present, the headers say 3"));
  std::filesystem::remove(dir_.file(kManifestName));
  EXPECT_THAT(load_error(), HasSubstr("MANIFEST.pbtxt: missing"));
}

TEST_F(DatasetDir, SizeAndChecksumMismatchesAgainstTheManifest) {
  const std::string shard0 = dir_.file(shard_file_name(0, 3));
  std::string bytes = read_bytes(shard0);
  write_bytes(shard0, bytes + "x");
  EXPECT_THAT(load_error(), HasSubstr(shard0 + ": " + std::to_string(bytes.size() + 1) + " bytes, the manifest says"));
  write_bytes(shard0, bytes);
  DatasetManifest manifest = read_manifest(dir_.path().string());
  manifest.mutable_shards(0)->set_crc32c(manifest.shards(0).crc32c() ^ 1);
  write_file_atomically(dir_.file(kManifestName), manifest.DebugString());
  EXPECT_THAT(error_of([&] { verify_path(dir_.path().string()); }), HasSubstr("whole-file CRC32C"));
}

TEST_F(DatasetDir, AShardCopiedOverASiblingIsRejectedByEveryReader) {
  const std::string one = dir_.file(shard_file_name(1, 3)), two = dir_.file(shard_file_name(2, 3));
  ASSERT_EQ(std::filesystem::file_size(one), std::filesystem::file_size(two));  // so the manifest's sizes still match
  std::filesystem::copy_file(one, two, std::filesystem::copy_options::overwrite_existing);
  const std::string expected = two + ": header says shard_index 1";
  EXPECT_THAT(load_error(), HasSubstr(expected));
  EXPECT_THAT(error_of([&] { verify_path(dir_.path().string()); }), HasSubstr(expected));
  EXPECT_THAT(error_of([&] { compute_stats(dir_.path().string(), {0.5f}); }), HasSubstr(expected));
  EXPECT_THAT(error_of([&] { write_manifest(dir_.path().string()); }), HasSubstr("file name says otherwise"));
  // Checked alone (shards verify FILE), the copy's name disagrees with its header too.
  EXPECT_THAT(error_of([&] { verify_path(two); }), HasSubstr(two + ": header says shard_index 1 of shard_count 3, the file name says otherwise"));
  EXPECT_NO_THROW(verify_path(one));
  // Under a name of its own the copy is a second shard 1.
  std::filesystem::copy_file(dir_.file(shard_file_name(1, 3)), dir_.file("copy of shard 1.shard"));
  std::filesystem::remove(two);
  EXPECT_THAT(error_of([&] { write_manifest(dir_.path().string()); }), HasSubstr("shard_index 1 also in"));
}

TEST_F(DatasetDir, EveryManifestFieldIsCheckedAgainstTheShards) {
  const DatasetManifest good = read_manifest(dir_.path().string());
  const std::vector<std::pair<std::function<void(DatasetManifest&)>, std::string>> edits{
      {[](DatasetManifest& m) { m.set_task("CarGoal"); }, "field 'task' is CarGoal"},
      {[](DatasetManifest& m) { m.set_obs_dim(m.obs_dim() + 1); }, "field 'obs_dim'"},
      {[](DatasetManifest& m) { m.set_action_dim(m.action_dim() + 1); }, "field 'action_dim'"},
      {[](DatasetManifest& m) { m.set_num_costs(1); }, "field 'num_costs'"},
      {[](DatasetManifest& m) { m.set_phi(0.25); }, "field 'phi'"},
      {[](DatasetManifest& m) { m.set_dataset_seed(m.dataset_seed() + 1); }, "field 'dataset_seed'"},
      {[](DatasetManifest& m) { m.set_shard_count(4); }, "field 'shard_count'"},
      {[](DatasetManifest& m) { m.set_episodes(m.episodes() + 1); }, "field 'episodes'"},
      {[](DatasetManifest& m) { m.set_transitions(m.transitions() - 1); }, "field 'transitions'"},
      {[](DatasetManifest& m) { m.mutable_shards(1)->set_shard_index(2); }, "has shard_index 2"},
      {[](DatasetManifest& m) { m.mutable_shards(1)->set_crc32c(m.shards(1).crc32c() + 1); }, "whole-file CRC32C"},
      {[](DatasetManifest& m) { m.mutable_shards(1)->set_transitions(m.shards(1).transitions() + 1); }, "field 'transitions'"},
  };
  for (const auto& [edit, expected] : edits) {
    DatasetManifest m = good;
    edit(m);
    write_file_atomically(dir_.file(kManifestName), m.DebugString());
    EXPECT_THAT(load_error(), HasSubstr(expected));
    EXPECT_THAT(load_error(), HasSubstr(kManifestName));
    EXPECT_THAT(error_of([&] { verify_path(dir_.path().string()); }), HasSubstr(expected));
  }
  write_file_atomically(dir_.file(kManifestName), good.DebugString());
  EXPECT_NO_THROW(load_dataset(dir_.path().string()));
}

TEST_F(DatasetDir, EpisodeIdsMustLieInTheirShardsRange) {
  const std::string one = dir_.file(shard_file_name(1, 3));
  auto records = records_of(one);  // episodes 2 and 3, renumbered 4 and 5: shard 2's
  for (auto& record : records)
    if (record.has_block())
      for (int i = 0; i < record.block().episode_id_size(); ++i) record.mutable_block()->set_episode_id(i, record.block().episode_id(i) + 2);
  write_records(one, records);
  EXPECT_THAT(load_error(), HasSubstr(one + ": record 1 at byte"));
  EXPECT_THAT(load_error(), HasSubstr("episode id outside this shard's range [2, 4)"));
  EXPECT_THAT(error_of([&] { write_manifest(dir_.path().string()); }), HasSubstr("must hold ids [2, 4)"));
}

TEST_F(DatasetDir, HeadersOfOneDatasetAgreeOnLimitsNamesAndParameters) {
  const std::string one = dir_.file(shard_file_name(1, 3));
  const auto original = records_of(one);
  const std::vector<std::pair<std::function<void(ShardHeader&)>, std::string>> edits{
      {[](ShardHeader& h) { h.set_cost_limits(0, 0.5f); }, "'cost_limits' differs"},
      {[](ShardHeader& h) { h.set_obs_names(0, "renamed"); }, "'obs_names' differs"},
      {[](ShardHeader& h) { h.set_cost_names(1, "renamed"); }, "'cost_names' differs"},
      {[](ShardHeader& h) { (*h.mutable_task_parameters())["extra"] = 1.0; }, "'task_parameters' differs"},
  };
  for (const auto& [edit, expected] : edits) {
    auto records = original;
    edit(*records[0].mutable_header());
    write_records(one, records);
    EXPECT_THAT(error_of([&] { write_manifest(dir_.path().string()); }), HasSubstr(one + ": header field " + expected));
  }
}

// The comparison walks the message's descriptor: a field the format gains later is compared
// without a code change (a copy of ShardHeader with one more field, built at run time).
TEST(HeaderAgreement, AFieldAddedToTheMessageIsComparedWithoutCodeChanges) {
  google::protobuf::FileDescriptorProto file;
  ShardHeader::descriptor()->file()->CopyTo(&file);
  for (auto& message : *file.mutable_message_type()) {
    if (message.name() != "ShardHeader") continue;
    auto* added = message.add_field();
    added->set_name("added_later");
    added->set_number(99);
    added->set_type(google::protobuf::FieldDescriptorProto::TYPE_STRING);
    added->set_label(google::protobuf::FieldDescriptorProto::LABEL_OPTIONAL);
  }
  google::protobuf::DescriptorPool pool;
  const google::protobuf::Descriptor* type = pool.BuildFile(file)->FindMessageTypeByName("ShardHeader");
  ASSERT_NE(type, nullptr);
  ASSERT_NE(type->FindFieldByName("added_later"), nullptr);
  google::protobuf::DynamicMessageFactory factory(&pool);
  ShardHeader header;
  header.set_task("PointGoal");
  header.add_cost_limits(0.8f);
  (*header.mutable_task_parameters())["extent"] = 2.0;
  std::unique_ptr<google::protobuf::Message> first(factory.GetPrototype(type)->New()), other(factory.GetPrototype(type)->New());
  ASSERT_TRUE(first->ParseFromString(header.SerializeAsString()));
  ASSERT_TRUE(other->ParseFromString(header.SerializeAsString()));
  EXPECT_NO_THROW(check_same_dataset(*first, *other, "b.shard"));
  const google::protobuf::Reflection* reflection = other->GetReflection();
  reflection->SetUInt32(other.get(), type->FindFieldByName("shard_index"), 3);  // per shard: never compared
  reflection->SetInt64(other.get(), type->FindFieldByName("created_unix_seconds"), 12345);
  EXPECT_NO_THROW(check_same_dataset(*first, *other, "b.shard"));
  reflection->SetString(other.get(), type->FindFieldByName("added_later"), "a value the first shard lacks");
  EXPECT_THAT(error_of([&] { check_same_dataset(*first, *other, "b.shard"); }), HasSubstr("b.shard: header field 'added_later' differs"));
  // The action range, which the old hand list missed.
  ShardHeader ranged = header;
  ranged.add_action_low(-1.0f), ranged.add_action_high(1.0f);
  EXPECT_THAT(error_of([&] { check_same_dataset(header, ranged, "c.shard"); }), HasSubstr("c.shard: header field 'action_low' differs"));
}

TEST_F(DatasetDir, ShardsOfAnotherDatasetAreRefused) {
  SyntheticDataSpec other = spec_;
  other.seed = 99;
  TempDir other_dir;
  write_synthetic_dataset(other, other_dir.path().string());
  std::filesystem::copy_file(other_dir.file(shard_file_name(1, 3)), dir_.file(shard_file_name(1, 3)),
                             std::filesystem::copy_options::overwrite_existing);
  EXPECT_THAT(error_of([&] { write_manifest(dir_.path().string()); }), HasSubstr("'dataset_seed' differs"));
}

}  // namespace
}  // namespace poce
