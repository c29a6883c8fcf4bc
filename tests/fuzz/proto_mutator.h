#pragma once
// Structure-aware mutation of any protobuf message through reflection (issue 38): one field,
// anywhere in the message tree, gets an edge value, a nudge, a cleared or doubled repeated
// element or mutated text, so that an input stays a parseable message and reaches the checks
// behind the parser. Debian packages no libprotobuf-mutator; this is the part we need of it.
#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>
#include <google/protobuf/text_format.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "shared/crc32c.h"
#include "tests/fuzz/fuzz_input.h"

namespace poce::fuzz {

namespace detail {

using google::protobuf::FieldDescriptor;
using google::protobuf::Message;
using google::protobuf::Reflection;

struct Site {
  Message* message;
  const FieldDescriptor* field;
};

// Every field of the message and of the messages it holds (unset singular fields included,
// so that a mutation can also set one).
inline void collect_sites(Message& message, std::vector<Site>& sites, int depth = 0) {
  const Reflection& r = *message.GetReflection();
  const auto& d = *message.GetDescriptor();
  for (int i = 0; i < d.field_count(); ++i) {
    const FieldDescriptor* f = d.field(i);
    sites.push_back({&message, f});
    if (f->cpp_type() != FieldDescriptor::CPPTYPE_MESSAGE || depth > 4) continue;
    if (f->is_repeated()) {
      for (int j = 0; j < r.FieldSize(message, f); ++j) collect_sites(*r.MutableRepeatedMessage(&message, f, j), sites, depth + 1);
    } else if (r.HasField(message, f)) {
      collect_sites(*r.MutableMessage(&message, f), sites, depth + 1);
    }
  }
}

template <typename T>
T edge_integer(T current, std::mt19937& rng) {
  using L = std::numeric_limits<T>;
  const T edges[] = {T(0), T(1), T(2), T(current + 1), T(current - 1), L::max(), L::min(), T(current * 2), T(-1)};
  return edges[rng() % (sizeof edges / sizeof edges[0])];
}

template <typename T>
T edge_real(T current, std::mt19937& rng) {
  using L = std::numeric_limits<T>;
  const T edges[] = {T(0), T(-0.0), T(1), T(-1), T(7), T(0.5), L::quiet_NaN(), L::infinity(), -L::infinity(),
                     L::max(), L::denorm_min(), T(current * 2), T(-current), T(current + 1)};
  return edges[rng() % (sizeof edges / sizeof edges[0])];
}

// A new value for a scalar field (element `index` when repeated, -1 when singular).
inline void set_scalar(Message& m, const FieldDescriptor* f, int index, std::mt19937& rng, ByteMutator bytes) {
  const Reflection& r = *m.GetReflection();
  const bool rep = index >= 0;
#define POCE_FUZZ_SET(Type, Name, make)                                              \
  {                                                                                  \
    const Type now = rep ? r.GetRepeated##Name(m, f, index) : r.Get##Name(m, f);      \
    const Type next = make;                                                          \
    if (rep) r.SetRepeated##Name(&m, f, index, next); else r.Set##Name(&m, f, next);  \
    return;                                                                          \
  }
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_INT32: POCE_FUZZ_SET(int32_t, Int32, edge_integer(now, rng))
    case FieldDescriptor::CPPTYPE_INT64: POCE_FUZZ_SET(int64_t, Int64, edge_integer(now, rng))
    case FieldDescriptor::CPPTYPE_UINT32: POCE_FUZZ_SET(uint32_t, UInt32, edge_integer(now, rng))
    case FieldDescriptor::CPPTYPE_UINT64: POCE_FUZZ_SET(uint64_t, UInt64, edge_integer(now, rng))
    case FieldDescriptor::CPPTYPE_FLOAT: POCE_FUZZ_SET(float, Float, edge_real(now, rng))
    case FieldDescriptor::CPPTYPE_DOUBLE: POCE_FUZZ_SET(double, Double, edge_real(now, rng))
    case FieldDescriptor::CPPTYPE_BOOL: POCE_FUZZ_SET(bool, Bool, !now)
    case FieldDescriptor::CPPTYPE_ENUM: POCE_FUZZ_SET(int, EnumValue, static_cast<int>(rng() % 4))
    case FieldDescriptor::CPPTYPE_STRING: {
      std::string text = rep ? r.GetRepeatedString(m, f, index) : r.GetString(m, f);
      mutate_text_bytes(text, bytes);
      if (rep) r.SetRepeatedString(&m, f, index, text); else r.SetString(&m, f, text);
      return;
    }
    case FieldDescriptor::CPPTYPE_MESSAGE: return;
  }
#undef POCE_FUZZ_SET
}

// Appends one element: a copy of an existing one where there is one, else a default.
inline void add_element(Message& m, const FieldDescriptor* f, std::mt19937& rng) {
  const Reflection& r = *m.GetReflection();
  const int n = r.FieldSize(m, f);
  const int from = n ? static_cast<int>(rng() % n) : -1;
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_INT32: r.AddInt32(&m, f, from < 0 ? 0 : r.GetRepeatedInt32(m, f, from)); break;
    case FieldDescriptor::CPPTYPE_INT64: r.AddInt64(&m, f, from < 0 ? 0 : r.GetRepeatedInt64(m, f, from)); break;
    case FieldDescriptor::CPPTYPE_UINT32: r.AddUInt32(&m, f, from < 0 ? 0 : r.GetRepeatedUInt32(m, f, from)); break;
    case FieldDescriptor::CPPTYPE_UINT64: r.AddUInt64(&m, f, from < 0 ? 0 : r.GetRepeatedUInt64(m, f, from)); break;
    case FieldDescriptor::CPPTYPE_FLOAT: r.AddFloat(&m, f, from < 0 ? 0 : r.GetRepeatedFloat(m, f, from)); break;
    case FieldDescriptor::CPPTYPE_DOUBLE: r.AddDouble(&m, f, from < 0 ? 0 : r.GetRepeatedDouble(m, f, from)); break;
    case FieldDescriptor::CPPTYPE_BOOL: r.AddBool(&m, f, from >= 0 && r.GetRepeatedBool(m, f, from)); break;
    case FieldDescriptor::CPPTYPE_ENUM: r.AddEnumValue(&m, f, from < 0 ? 0 : r.GetRepeatedEnumValue(m, f, from)); break;
    case FieldDescriptor::CPPTYPE_STRING: r.AddString(&m, f, from < 0 ? "" : r.GetRepeatedString(m, f, from)); break;
    case FieldDescriptor::CPPTYPE_MESSAGE: {
      Message* added = r.AddMessage(&m, f);
      if (from >= 0) added->CopyFrom(r.GetRepeatedMessage(m, f, from));
      break;
    }
  }
}

}  // namespace detail

// One change somewhere in `message`.
inline void mutate_message(google::protobuf::Message& message, std::mt19937& rng, ByteMutator bytes) {
  using detail::FieldDescriptor;
  std::vector<detail::Site> sites;
  detail::collect_sites(message, sites);
  if (sites.empty()) return;
  const auto [m, f] = sites[rng() % sites.size()];
  const auto& r = *m->GetReflection();
  if (f->is_repeated()) {
    const int n = r.FieldSize(*m, f);
    switch (rng() % 4) {
      case 0: if (n) r.RemoveLast(m, f); break;
      case 1: detail::add_element(*m, f, rng); break;
      case 2: if (n > 1) r.SwapElements(m, f, static_cast<int>(rng() % n), static_cast<int>(rng() % n)); break;
      default:
        if (n && f->cpp_type() != FieldDescriptor::CPPTYPE_MESSAGE) detail::set_scalar(*m, f, static_cast<int>(rng() % n), rng, bytes);
        else if (!n) detail::add_element(*m, f, rng);
    }
  } else if (f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
    if (r.HasField(*m, f) && rng() % 2) r.ClearField(m, f);
    else r.MutableMessage(m, f);  // set an absent one
  } else if (r.HasField(*m, f) && rng() % 8 == 0) {
    r.ClearField(m, f);
  } else {
    detail::set_scalar(*m, f, -1, rng, bytes);
  }
}

// A protobuf text-format input mutated as the message (or, when it does not parse, as bytes).
template <typename Message>
size_t mutate_text_message(uint8_t* data, size_t size, size_t max_size, unsigned seed, ByteMutator bytes) {
  std::mt19937 rng(seed);
  Message message;
  if (rng() % 4 == 0 || !google::protobuf::TextFormat::ParseFromString(std::string(reinterpret_cast<const char*>(data), size), &message))
    return bytes(data, size, max_size);
  mutate_message(message, rng, bytes);
  std::string text;
  google::protobuf::TextFormat::PrintToString(message, &text);
  if (text.size() > max_size) return bytes(data, size, max_size);
  std::copy(text.begin(), text.end(), data);
  return text.size();
}

// A file that is a binary message followed by its masked CRC32C (a checkpoint, a policy file)
// mutated as the message, its CRC made valid again (or, now and then or when it does not
// parse, as bytes).
template <typename Message>
size_t mutate_checksummed_message(uint8_t* data, size_t size, size_t max_size, unsigned seed, ByteMutator bytes) {
  constexpr size_t kCrcBytes = 4;
  std::mt19937 rng(seed);
  Message message;
  if (size < kCrcBytes || rng() % 8 == 0 || !message.ParseFromArray(data, static_cast<int>(size - kCrcBytes))) return bytes(data, size, max_size);
  mutate_message(message, rng, bytes);
  std::string out = message.SerializeAsString();
  const uint32_t crc = mask_crc(crc32c(out.data(), out.size()));
  for (size_t i = 0; i < kCrcBytes; ++i) out.push_back(static_cast<char>(crc >> (8 * i)));
  if (out.size() > max_size) return bytes(data, size, max_size);
  std::copy(out.begin(), out.end(), data);
  return out.size();
}

}  // namespace poce::fuzz
