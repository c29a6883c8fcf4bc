#include "trainer/run/inputs.h"

#include <algorithm>
#include <cmath>

#include "shared/error.h"

namespace poce::trainer {

void InputTransform::apply(const float* raw_obs, float* out) const {
  for (size_t j = 0; j < kept.size(); ++j) out[j] = std::clamp((raw_obs[kept[j]] - mean[j]) * scale[j], -clip, clip);
}

void InputTransform::save(nn::Checkpoint& c) const {
  auto put = [&](const char* name, const auto& values) {
    auto* t = c.add_tensors();
    t->set_name(name);
    for (auto v : values) t->add_values(static_cast<float>(v));
  };
  put("input_kept", kept);
  put("input_mean", mean);
  put("input_scale", scale);
  (*c.mutable_scalars())["input_clip"] = clip;
}

InputTransform InputTransform::load(const nn::Checkpoint& c, const std::string& path) {
  InputTransform t;
  const auto& scalars = c.scalars();
  if (!scalars.count("obs_dim") || !scalars.count("num_costs")) throw Error(path + ": checkpoint lacks obs_dim or num_costs");
  t.obs_dim = static_cast<int>(scalars.at("obs_dim"));
  t.num_costs = static_cast<int>(scalars.at("num_costs"));
  if (!scalars.count("input_clip")) throw Error(path + ": checkpoint has no 'input_clip' (written before input normalisation; train it again)");
  t.clip = static_cast<float>(scalars.at("input_clip"));
  auto get = [&](const char* name) -> const checkpoint::Tensor& {
    for (const auto& tensor : c.tensors())
      if (tensor.name() == name) return tensor;
    throw Error(path + ": checkpoint has no '" + name + "' (written before input normalisation; train it again)");
  };
  for (float v : get("input_kept").values()) t.kept.push_back(static_cast<int>(v));
  t.mean.assign(get("input_mean").values().begin(), get("input_mean").values().end());
  t.scale.assign(get("input_scale").values().begin(), get("input_scale").values().end());
  const bool ordered = std::is_sorted(t.kept.begin(), t.kept.end()) &&
                       std::adjacent_find(t.kept.begin(), t.kept.end()) == t.kept.end();
  if (t.mean.size() != t.kept.size() || t.scale.size() != t.kept.size() || !ordered ||
      (!t.kept.empty() && (t.kept.front() < 0 || t.kept.back() >= t.obs_dim)))
    throw Error(path + ": checkpoint's input transform is malformed");
  return t;
}

std::vector<int> kept_dimensions(const std::vector<std::string>& names, const std::vector<std::string>& exclude) {
  std::vector<bool> drop(names.size(), false);
  for (const std::string& entry : exclude) {
    bool matched = false;
    for (size_t j = 0; j < names.size(); ++j)
      if (names[j] == entry || names[j].rfind(entry + "_", 0) == 0) drop[j] = matched = true;
    if (!matched) {
      std::string known;
      for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
      throw Error("--obs-exclude: '" + entry + "' names no observation dimension (the dataset's: " + known + ")");
    }
  }
  std::vector<int> kept;
  for (size_t j = 0; j < names.size(); ++j)
    if (!drop[j]) kept.push_back(static_cast<int>(j));
  if (kept.empty()) throw Error("--obs-exclude removes every observation dimension");
  return kept;
}

std::vector<std::string> default_obs_exclude(const std::string& task) {
  if (task == "PointGoal" || task == "CarGoal") return {"accelerometer", "velocimeter", "gyro"};
  if (task == "AntVelocity") return {"torso"};  // the gait reads its joints and its clock, never the torso
  return {};
}

InputTransform fit_input_transform(const TransitionArrays& d, std::vector<int> kept, bool normalise) {
  InputTransform t;
  t.obs_dim = static_cast<int>(d.obs_dim);
  t.num_costs = static_cast<int>(d.num_costs);
  t.kept = std::move(kept);
  t.mean.assign(t.kept.size(), 0.0f);
  t.scale.assign(t.kept.size(), 1.0f);
  if (!normalise || d.size == 0) return t;
  t.clip = InputTransform::kClip;
  for (size_t j = 0; j < t.kept.size(); ++j) {
    double sum = 0, sum_sq = 0;
    for (size_t i = 0; i < d.size; ++i) sum += d.obs[i * d.obs_dim + t.kept[j]];
    const double m = sum / d.size;
    for (size_t i = 0; i < d.size; ++i) {
      const double x = d.obs[i * d.obs_dim + t.kept[j]] - m;
      sum_sq += x * x;
    }
    t.mean[j] = static_cast<float>(m);
    t.scale[j] = static_cast<float>(1.0 / std::max(std::sqrt(sum_sq / d.size), double(InputTransform::kStdFloor)));
  }
  return t;
}

void transform_observations(const InputTransform& t, TransitionArrays& d) {
  if (static_cast<int>(d.obs_dim) != t.obs_dim) throw Error("input transform made for another observation size");
  const size_t od = d.obs_dim, kd = t.kept.size();
  std::vector<float> row(kd);
  // Row i's kept values go to [i kd, (i + 1) kd), never past its raw start i od: in place is safe.
  for (std::vector<float>* column : {&d.obs, &d.next_obs}) {
    for (size_t i = 0; i < d.size; ++i) {
      t.apply(column->data() + i * od, row.data());
      std::copy(row.begin(), row.end(), column->data() + i * kd);
    }
    column->resize(d.size * kd);
  }
  d.obs_dim = kd;
}

void TransformedActor::act(const nn::MatrixRef<float>& state, nn::Matrix<float>& action) {
  const int kd = transform_.kept_obs_dim(), k = transform_.num_costs;
  if (input_.cols() != state.cols()) input_.resize(kd + k, state.cols());
  for (Eigen::Index b = 0; b < state.cols(); ++b) {
    transform_.apply(state.col(b).data(), input_.col(b).data());
    for (int j = 0; j < k; ++j) input_(kd + j, b) = state(transform_.obs_dim + j, b);
  }
  inner_.act(input_, action);
}

}  // namespace poce::trainer
