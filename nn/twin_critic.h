#pragma once
// Twin Q networks on (state, action) as one unit: one input buffer, both heads, the min,
// and the gradient with respect to the action that the actor's update needs.
#include "nn/mlp.h"

namespace poce::nn {

template <typename S>
class TwinCritic {
 public:
  struct Workspace {
    typename Mlp<S>::Workspace q1, q2;
    Matrix<S> input, min_q, action_grad;
  };

  TwinCritic(int state_dim, int action_dim, const std::vector<int>& hidden)
      : state_dim_(state_dim), action_dim_(action_dim), q1_(sizes(state_dim + action_dim, hidden)), q2_(sizes(state_dim + action_dim, hidden)) {}

  Mlp<S>& q1() { return q1_; }
  Mlp<S>& q2() { return q2_; }
  Mlp<S>& head(int i) { return i == 0 ? q1_ : q2_; }
  const Mlp<S>& head(int i) const { return i == 0 ? q1_ : q2_; }

  Workspace workspace(int batch) const {
    Workspace ws{q1_.workspace(batch), q2_.workspace(batch), {}, {}, {}};
    ws.input.resize(state_dim_ + action_dim_, batch);
    ws.min_q.resize(1, batch);
    ws.action_grad.resize(action_dim_, batch);
    return ws;
  }

  // Both heads on (state, action); results in ws.q1.out.back(), ws.q2.out.back() and ws.min_q.
  void forward(const MatrixRef<S>& state, const MatrixRef<S>& action, Workspace& ws) const {
    ws.input.topRows(state_dim_) = state;
    ws.input.bottomRows(action_dim_) = action;
    const Matrix<S>& a = q1_.forward(ws.input, ws.q1);
    const Matrix<S>& b = q2_.forward(ws.input, ws.q2);
    ws.min_q = a.cwiseMin(b);
  }
  const Matrix<S>& q(int i, const Workspace& ws) const { return (i == 0 ? ws.q1 : ws.q2).out.back(); }

  // Adds parameter gradients for dL/dQ1 and dL/dQ2 of the last forward.
  void backward(const MatrixRef<S>& d_q1, const MatrixRef<S>& d_q2, Workspace& ws) {
    q1_.backward(ws.input, d_q1, ws.q1);
    q2_.backward(ws.input, d_q2, ws.q2);
  }

  // dQ/d(action) of one head, for the last forward, into ws.action_grad; the parameters'
  // gradients also accumulate (callers that only want the action gradient zero them after).
  const Matrix<S>& action_gradient(int head_index, const MatrixRef<S>& d_q, Workspace& ws) {
    auto& net = head_index == 0 ? q1_ : q2_;
    auto& w = head_index == 0 ? ws.q1 : ws.q2;
    net.backward(ws.input, d_q, w, true);
    ws.action_grad = w.input_grad.bottomRows(action_dim_);
    return ws.action_grad;
  }

 private:
  static std::vector<int> sizes(int in, std::vector<int> hidden) {
    hidden.insert(hidden.begin(), in);
    hidden.push_back(1);
    return hidden;
  }
  int state_dim_, action_dim_;
  Mlp<S> q1_, q2_;
};

}  // namespace poce::nn
