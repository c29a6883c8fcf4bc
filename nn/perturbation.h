#pragma once
// BCQ's perturbation actor: a' = clamp(a + scale * tanh(net(s, a)), -1, 1) nudges a
// behaviour-model action by at most `scale` per dimension.
#include "nn/mlp.h"

namespace poce::nn {

template <typename S>
class PerturbationActor {
 public:
  struct Workspace {
    typename Mlp<S>::Workspace net;
    Matrix<S> input, action, d_net;
  };

  PerturbationActor(int state_dim, int action_dim, std::vector<int> hidden, S scale)
      : state_dim_(state_dim), action_dim_(action_dim), scale_(scale), net_(sizes(state_dim + action_dim, hidden, action_dim), Activation::kTanh) {}

  Mlp<S>& net() { return net_; }
  const Mlp<S>& net() const { return net_; }
  S scale() const { return scale_; }

  Workspace workspace(int batch) const {
    Workspace ws{net_.workspace(batch), {}, {}, {}};
    ws.input.resize(state_dim_ + action_dim_, batch);
    ws.action.resize(action_dim_, batch);
    ws.d_net.resize(action_dim_, batch);
    return ws;
  }

  // The perturbed actions of (state, action), into ws.action.
  const Matrix<S>& forward(const MatrixRef<S>& state, const MatrixRef<S>& action, Workspace& ws) const {
    ws.input.topRows(state_dim_) = state;
    ws.input.bottomRows(action_dim_) = action;
    ws.action = (action + scale_ * net_.forward(ws.input, ws.net)).cwiseMax(S(-1)).cwiseMin(S(1));
    return ws.action;
  }

  // Adds the parameter gradients of dL/d(perturbed action) for the last forward; the clamp
  // passes no gradient where it cut.
  void backward(const MatrixRef<S>& d_action, Workspace& ws) {
    const auto raw = ws.input.bottomRows(action_dim_) + scale_ * ws.net.out.back();
    ws.d_net = d_action.array() * scale_ * (raw.array().abs() < S(1)).template cast<S>();
    net_.backward(ws.input, ws.d_net, ws.net);
  }

 private:
  static std::vector<int> sizes(int in, std::vector<int> hidden, int out) {
    hidden.insert(hidden.begin(), in);
    hidden.push_back(out);
    return hidden;
  }
  int state_dim_, action_dim_;
  S scale_;
  Mlp<S> net_;
};

}  // namespace poce::nn
