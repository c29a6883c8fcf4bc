// poce_bullet._core: the batched tasks (envs::VectorEnv) and the collector's behaviour
// policies, with numpy views of the engine's own buffers. poce_bullet/envs.py builds the
// Gymnasium-style API on it.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <vector>

#include "collector/behaviour.h"
#include "envs/render_svg.h"
#include "envs/vector_env.h"
#include "shared/error.h"
#include "shared/rng.h"
#include "specs/task_specs.h"

namespace py = pybind11;
using poce::envs::VectorEnv;

namespace {

// A numpy view of `data` (rows x cols, or rows when cols is 0) that keeps `owner` alive.
template <typename T>
py::array view(py::handle owner, T* data, size_t rows, size_t cols, py::dtype dtype = py::dtype::of<T>()) {
  if (cols == 0) return py::array(dtype, {rows}, {sizeof(T)}, data, owner);
  return py::array(dtype, {rows, cols}, {cols * sizeof(T), sizeof(T)}, data, owner);
}

std::unique_ptr<VectorEnv> make_env(const std::string& task, size_t num_envs, uint32_t max_episode_steps, bool augment,
                                    int threads, bool trace) {
  return std::make_unique<VectorEnv>(poce::envs::VectorEnvConfig{task, num_envs, max_episode_steps, augment, threads, trace});
}

// Actions as the engine reads them: (num_envs, action_dim) float32 (the engine refuses NaN).
py::array_t<float, py::array::c_style> checked_actions(const VectorEnv& env, const py::handle& actions) {
  auto a = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(actions);
  if (!a) throw py::value_error("actions must be an array of numbers");
  const auto n = static_cast<py::ssize_t>(env.num_envs()), d = static_cast<py::ssize_t>(env.action_dim());
  if (a.ndim() != 2 || a.shape(0) != n || a.shape(1) != d) {
    std::string shape;
    for (py::ssize_t i = 0; i < a.ndim(); ++i) shape += (i ? ", " : "") + std::to_string(a.shape(i));
    throw py::value_error("actions have shape (" + shape + "), expected (" + std::to_string(n) + ", " + std::to_string(d) + ")");
  }
  return a;
}

py::dict privileged(const VectorEnv& env, size_t i) {
  if (i >= env.num_envs()) throw py::index_error("sub-environment " + std::to_string(i) + " of " + std::to_string(env.num_envs()));
  const poce::envs::PrivilegedState& s = env.task(i).privileged();
  py::dict d;
  d["x"] = s.x, d["y"] = s.y, d["z"] = s.z, d["yaw"] = s.yaw;
  d["vx"] = s.vx, d["vy"] = s.vy, d["vz"] = s.vz, d["yaw_rate"] = s.yaw_rate, d["speed"] = s.speed;
  if (!s.hazards.empty()) {
    d["goal"] = py::make_tuple(s.goal.x, s.goal.y);
    py::array_t<float> hazards({s.hazards.size(), size_t{2}});
    auto h = hazards.mutable_unchecked<2>();
    for (size_t k = 0; k < s.hazards.size(); ++k) h(k, 0) = s.hazards[k].x, h(k, 1) = s.hazards[k].y;
    d["hazards"] = hazards;
    d["hazard_radius"] = s.hazard_radius;
  }
  if (!s.joint_pos.empty()) d["joint_pos"] = py::array_t<float>(s.joint_pos.size(), s.joint_pos.data());
  if (!s.joint_vel.empty()) d["joint_vel"] = py::array_t<float>(s.joint_vel.size(), s.joint_vel.data());
  return d;
}

py::dict spec_dict(const poce::envs::TaskSpec& s) {
  py::dict d;
  d["name"] = s.name;
  d["obs_names"] = s.obs_names;
  d["action_names"] = s.action_names;
  d["cost_names"] = s.cost_names;
  d["max_episode_steps"] = s.max_episode_steps;
  d["control_dt"] = s.control_dt;
  d["parameters"] = s.parameters;
  return d;
}

// The collector's behaviour mix on every sub-environment: episode j of sub-environment i with
// seed s_i begins as the collector's episode j of a dataset with seed s_i (begin_mixed_episode).
class Behaviours {
 public:
  Behaviours(VectorEnv& env, double phi) : env_(env), phi_(phi), rngs_(env.num_envs()), actions_(env.num_envs() * env.action_dim()) {
    if (!(phi >= 0 && phi <= 1)) throw py::value_error("phi must be in [0, 1], got " + std::to_string(phi));
    for (size_t i = 0; i < env.num_envs(); ++i) policies_.push_back(poce::collector::make_behaviour(env.spec().name));
  }
  // Writes every sub-environment's action for its current state.
  void act() {
    const size_t ad = env_.action_dim();
    for (size_t i = 0; i < env_.num_envs(); ++i) {
      if (env_.elapsed()[i] == 0)  // an episode's first step: (re)draw its behaviour
        poce::collector::begin_mixed_episode(*policies_[i], rngs_[i], env_.seeds()[i], env_.episode()[i], phi_);
      policies_[i]->act(env_.task(i), std::span<float>(actions_.data() + i * ad, ad), rngs_[i]);
    }
  }
  float* actions() { return actions_.data(); }
  size_t num_envs() const { return env_.num_envs(); }
  size_t action_dim() const { return env_.action_dim(); }

 private:
  VectorEnv& env_;
  double phi_;
  std::vector<poce::Rng> rngs_;
  std::vector<std::unique_ptr<poce::collector::BehaviourPolicy>> policies_;
  std::vector<float> actions_;
};

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "POCE-Bullet's safety tasks, batched, in C++ (see poce_bullet.make)";
  // The engine's errors are all about its input (task, sizes, seeds, NaN actions).
  py::register_exception<poce::Error>(m, "Error", PyExc_ValueError);
  m.def("task_names", &poce::envs::task_names);
  m.def("task_spec", [](const std::string& name) { return spec_dict(poce::envs::task_spec(name)); });
  m.def("derive_seed", &poce::derive_seed, py::arg("seed"), py::arg("a"), py::arg("b") = 0);
  m.attr("STREAM_LAYOUT") = poce::stream::kLayout;
  m.attr("STREAM_BEHAVIOUR") = poce::stream::kBehaviour;
  m.attr("STREAM_EVALUATION_LAYOUT") = poce::stream::kEvaluationLayout;

  py::class_<VectorEnv>(m, "VectorEnv")
      .def(py::init(&make_env), py::arg("task"), py::arg("num_envs") = 1, py::arg("max_episode_steps") = 0,
           py::arg("augment") = false, py::arg("num_threads") = 1, py::arg("trace") = false)
      .def_property_readonly("spec", [](const VectorEnv& e) { return spec_dict(e.spec()); })
      .def_property_readonly("num_envs", &VectorEnv::num_envs)
      .def_property_readonly("obs_dim", &VectorEnv::obs_dim)
      .def_property_readonly("action_dim", &VectorEnv::action_dim)
      .def_property_readonly("num_costs", &VectorEnv::num_costs)
      .def_property_readonly("max_episode_steps", &VectorEnv::max_episode_steps)
      .def("reset", [](VectorEnv& e, const std::vector<uint64_t>& seeds, const std::vector<uint64_t>& layouts) {
             py::gil_scoped_release release;
             e.reset(seeds, layouts);
           }, py::arg("seeds"), py::arg("layouts") = std::vector<uint64_t>{})
      .def("reset_next", [](VectorEnv& e) {
        py::gil_scoped_release release;
        e.reset_next();
      })
      .def("step", [](VectorEnv& e, const py::handle& actions) {
        const auto a = checked_actions(e, actions);
        const std::span<const float> values(a.data(), e.num_envs() * e.action_dim());
        py::gil_scoped_release release;
        e.step(values);
      }, py::arg("actions"), "Steps every sub-environment; the output views are overwritten in place")
      // Views of the engine's buffers, valid for the env's lifetime and rewritten by every reset and step.
      .def_property_readonly("obs", [](py::object self) { auto& e = self.cast<VectorEnv&>(); return view(self, e.obs().data(), e.num_envs(), e.obs_dim()); })
      .def_property_readonly("final_obs", [](py::object self) { auto& e = self.cast<VectorEnv&>(); return view(self, e.final_obs().data(), e.num_envs(), e.obs_dim()); })
      .def_property_readonly("reward", [](py::object self) { auto& e = self.cast<VectorEnv&>(); return view(self, e.reward().data(), e.num_envs(), 0); })
      .def_property_readonly("cost", [](py::object self) { auto& e = self.cast<VectorEnv&>(); return view(self, e.cost().data(), e.num_envs(), e.num_costs()); })
      .def_property_readonly("max_cost", [](py::object self) { auto& e = self.cast<VectorEnv&>(); return view(self, e.max_cost().data(), e.num_envs(), e.num_costs()); })
      .def_property_readonly("terminated", [](py::object self) { auto& e = self.cast<VectorEnv&>(); return view(self, e.terminated().data(), e.num_envs(), 0, py::dtype("bool")); })
      .def_property_readonly("truncated", [](py::object self) { auto& e = self.cast<VectorEnv&>(); return view(self, e.truncated().data(), e.num_envs(), 0, py::dtype("bool")); })
      .def_property_readonly("episode", [](py::object self) { auto& e = self.cast<VectorEnv&>(); return view(self, e.episode().data(), e.num_envs(), 0); })
      .def_property_readonly("seeds", [](py::object self) { auto& e = self.cast<VectorEnv&>(); return view(self, e.seeds().data(), e.num_envs(), 0); })
      .def_property_readonly("elapsed", [](py::object self) { auto& e = self.cast<VectorEnv&>(); return view(self, e.elapsed().data(), e.num_envs(), 0); })
      .def("privileged", &privileged, py::arg("index") = 0, "Sub-environment i's ground truth (pose, velocities, goal, hazards, joints)")
      .def("render_svg", [](const VectorEnv& e) {
        if (!e.config().trace_first) throw py::value_error("render() needs the env made with render_mode='svg'");
        return poce::envs::render_svg(e.trace());
      });

  py::class_<Behaviours>(m, "Behaviours")
      .def(py::init<VectorEnv&, double>(), py::arg("env"), py::arg("phi"), py::keep_alive<1, 2>())
      .def("act", &Behaviours::act, "Writes the behaviour's actions for the current states into .actions")
      .def_property_readonly("actions", [](py::object self) {
        auto& b = self.cast<Behaviours&>();
        return view(self, b.actions(), b.num_envs(), b.action_dim());
      });
}
