// The network core: finite-difference gradient checks in double precision (central
// differences, h = 1e-6, relative tolerance 1e-5), Adam against hand-computed values,
// checkpoints, and a small regression that trains.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <functional>

#include "shared/error.h"
#include "tests/gradient_check.h"
#include "tests/test_util.h"
#include "nn/checkpoint.h"
#include "nn/cvae.h"
#include "nn/losses.h"
#include "nn/perturbation.h"
#include "nn/policy.h"
#include "nn/twin_critic.h"

namespace poce::nn {
namespace {

using Md = Matrix<double>;
using Vd = Vector<double>;
using testing::expect_gradient;

Md random_matrix(Rng& rng, int rows, int cols, double scale = 1.0) {
  Md m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = scale * rng.normal();
  return m;
}

TEST(GradientCheck, MlpParametersAndInputForEachActivation) {
  for (Activation out : {Activation::kNone, Activation::kTanh, Activation::kRelu}) {
    Rng rng(1);
    Mlp<double> net({5, 7, 6, 3}, out);
    net.init(rng);
    auto ws = net.workspace(4);
    Md x = random_matrix(rng, 5, 4), c = random_matrix(rng, 3, 4);
    auto loss = [&] { return (net.forward(x, ws).array() * c.array()).sum(); };
    loss();
    net.zero_grad();
    net.backward(x, c, ws, true);
    const Vd grads = net.grads();
    const Md input_grad = ws.input_grad;
    expect_gradient(loss, net.params().data(), net.params().size(), grads.data(), "params");
    expect_gradient(loss, x.data(), x.size(), input_grad.data(), "input");
  }
}

TEST(GradientCheck, MseAndCqlPenaltyAndWeightedLikelihood) {
  Rng rng(2);
  Md pred = random_matrix(rng, 2, 5), target = random_matrix(rng, 2, 5), grad;
  auto mse = [&] { Md g; return mse_loss<double>(pred, target, g); };
  mse_loss<double>(pred, target, grad);
  expect_gradient(mse, pred.data(), pred.size(), Md(grad).data(), "mse");

  Md q = random_matrix(rng, 6, 4, 3.0), log_density = random_matrix(rng, 6, 4), q_data = random_matrix(rng, 1, 4);
  Md g_samples, g_data;
  auto cql = [&] { Md a, b; return cql_penalty<double>(q, log_density, q_data, a, b); };
  cql_penalty<double>(q, log_density, q_data, g_samples, g_data);
  const Md gs = g_samples, gd = g_data;
  expect_gradient(cql, q.data(), q.size(), gs.data(), "cql samples");
  expect_gradient(cql, q_data.data(), q_data.size(), gd.data(), "cql data");
  // The logsumexp of constant samples is the constant plus log(count).
  Md flat = Md::Constant(6, 1, 2.0), zero = Md::Zero(6, 1), data = Md::Constant(1, 1, 2.0);
  EXPECT_NEAR(cql_penalty<double>(flat, zero, data, g_samples, g_data), std::log(6.0), 1e-12);

  Md log_prob = random_matrix(rng, 1, 5), weight = random_matrix(rng, 1, 5).cwiseAbs();
  auto bc = [&] { Md g; return weighted_log_likelihood_loss<double>(log_prob, weight, g); };
  weighted_log_likelihood_loss<double>(log_prob, weight, grad);
  expect_gradient(bc, log_prob.data(), log_prob.size(), Md(grad).data(), "weighted likelihood");
}

// The dynamics model's heads: the Gaussian NLL in its mean and log-variance, and the soft bounds
// of the log-variance (checked on a block with an outer stride, as the model passes them).
TEST(GradientCheck, GaussianNllAndBoundedLogVariance) {
  Rng rng(4);
  Md mean = random_matrix(rng, 3, 5), log_var = random_matrix(rng, 3, 5), target = random_matrix(rng, 3, 5), gm, gv;
  auto nll = [&] { Md a, b; return gaussian_nll_loss<double>(mean, log_var, target, a, b); };
  gaussian_nll_loss<double>(mean, log_var, target, gm, gv);
  const Md grad_mean = gm, grad_log_var = gv;
  expect_gradient(nll, mean.data(), mean.size(), grad_mean.data(), "nll mean");
  expect_gradient(nll, log_var.data(), log_var.size(), grad_log_var.data(), "nll log-variance");

  Md both = random_matrix(rng, 6, 4, 6.0), v, dv, weights = random_matrix(rng, 3, 4);
  auto bounded = [&] { Md a, b; bound_log_variance<double>(both.bottomRows(3), -10.0, 0.5, a, b); return (a.array() * weights.array()).sum(); };
  bound_log_variance<double>(both.bottomRows(3), -10.0, 0.5, v, dv);
  EXPECT_GE(v.minCoeff(), -10.0);
  EXPECT_LE(v.maxCoeff(), 0.5 + 1e-4);  // soft: above hi by at most log1p(exp(-(hi - lo)))
  const Md chain = dv.cwiseProduct(weights);
  Md analytic = Md::Zero(6, 4);
  analytic.bottomRows(3) = chain;
  expect_gradient(bounded, both.data(), both.size(), analytic.data(), "bounded log-variance");
}

TEST(GradientCheck, TanhGaussianPolicySampleAndLogProb) {
  Rng rng(3);
  TanhGaussianPolicy<double> policy(4, 2, {8, 8});
  policy.net().init(rng);
  auto ws = policy.workspace(5);
  Md x = random_matrix(rng, 4, 5);
  ws.eps = random_matrix(rng, 2, 5);
  Md c_action = random_matrix(rng, 2, 5), c_log_prob = random_matrix(rng, 1, 5);
  auto loss = [&] {
    policy.sample(x, ws);
    return (ws.action.array() * c_action.array()).sum() + (ws.log_prob.array() * c_log_prob.array()).sum();
  };
  loss();
  policy.net().zero_grad();
  policy.backward(x, c_action, c_log_prob, ws, true);
  const Vd grads = policy.net().grads();
  const Md input_grad = ws.net.input_grad;
  expect_gradient(loss, policy.net().params().data(), policy.net().params().size(), grads.data(), "policy params");
  expect_gradient(loss, x.data(), x.size(), input_grad.data(), "policy input");

  // The log-likelihood of given actions; its value agrees with sample()'s at the sampled action.
  policy.sample(x, ws);
  const Md sampled = ws.action, sampled_log_prob = ws.log_prob;
  policy.log_prob_of(x, sampled, ws, 1 - 1e-9);
  for (int b = 0; b < 5; ++b) EXPECT_NEAR(ws.log_prob(0, b), sampled_log_prob(0, b), 1e-6);
  Md actions = random_matrix(rng, 2, 5).array().tanh();
  auto likelihood = [&] {
    policy.log_prob_of(x, actions, ws, 1 - 1e-9);
    return (ws.log_prob.array() * c_log_prob.array()).sum();
  };
  likelihood();
  policy.net().zero_grad();
  policy.log_prob_backward(x, c_log_prob, ws);
  const Vd bc_grads = policy.net().grads();
  expect_gradient(likelihood, policy.net().params().data(), policy.net().params().size(), bc_grads.data(), "log-likelihood params");

  // Targets at +-1 are read as +-target_limit: the same likelihood as of the clipped action.
  Md saturated = actions, clipped = actions;
  saturated.row(0).setConstant(1.0);
  clipped.row(0).setConstant(0.99);
  policy.log_prob_of(x, clipped, ws, 0.99);
  const Md clipped_log_prob = ws.log_prob;
  policy.log_prob_of(x, saturated, ws, 0.99);
  for (int b = 0; b < 5; ++b) EXPECT_EQ(ws.log_prob(0, b), clipped_log_prob(0, b));
  EXPECT_NEAR(ws.pre_tanh(0, 0), std::atanh(0.99), 1e-12);
}

// POCE's and C-CRR's N samples per state run the network once per state: the same bits as
// sampling the repeated states, in fp32 at the public configuration's and the studies' widths.
TEST(TanhGaussianPolicy, RepeatedSamplesAreTheSamplesOfRepeatedStates) {
  for (int width : {128, 256}) {
    Rng rng(17);
    TanhGaussianPolicy<float> policy(45, 2, {width, width});
    policy.net().init(rng);
    const int B = 256, N = 10;
    const Matrix<float> x = random_matrix(rng, 45, B).cast<float>();
    Matrix<float> x_rep(45, N * B);
    for (int n = 0; n < N; ++n) x_rep.middleCols(n * B, B) = x;
    auto repeated = policy.workspace(B, N), plain = policy.workspace(N * B);
    repeated.eps = random_matrix(rng, 2, N * B).cast<float>();
    plain.eps = repeated.eps;
    policy.sample_repeated(x, N, repeated);
    policy.sample(x_rep, plain);
    EXPECT_EQ(repeated.action, plain.action) << width;
    EXPECT_EQ(repeated.log_prob, plain.log_prob) << width;
    EXPECT_EQ(repeated.std, plain.std) << width;
    EXPECT_EQ(repeated.net.out.back().cols(), B) << "the network ran on B states";
  }
}

TEST(GradientCheck, TanhGaussianPolicyMeanAction) {
  Rng rng(13);
  TanhGaussianPolicy<double> policy(4, 2, {8, 8});
  policy.net().init(rng);
  auto ws = policy.workspace(5);
  Md x = random_matrix(rng, 4, 5), target = random_matrix(rng, 2, 5).array().tanh(), grad;
  auto loss = [&] {
    policy.mean_action(x, ws);
    Md g;
    return mse_loss<double>(ws.action, target, g);
  };
  policy.mean_action(x, ws);
  mse_loss<double>(ws.action, target, grad);
  policy.net().zero_grad();
  policy.mean_action_backward(x, grad, ws);
  const Vd grads = policy.net().grads();
  expect_gradient(loss, policy.net().params().data(), policy.net().params().size(), grads.data(), "mean action params");
  // The same action as the evaluation path's tanh(mean).
  Md deterministic;
  auto net_ws = policy.net().workspace(5);
  policy.mean_action(x, net_ws, deterministic);
  EXPECT_LT((deterministic - ws.action).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(GradientCheck, CvaeLoss) {
  Rng rng(4);
  Cvae<double> cvae(4, 2, 4, {9, 9});
  cvae.encoder().init(rng);
  cvae.decoder().init(rng);
  auto ws = cvae.workspace(6);
  Md state = random_matrix(rng, 4, 6), action = random_matrix(rng, 2, 6).array().tanh();
  ws.eps = random_matrix(rng, 4, 6);
  auto loss = [&] { return cvae.loss_and_backward(state, action, ws, 0.5); };
  loss();
  cvae.encoder().zero_grad();
  cvae.decoder().zero_grad();
  loss();
  const Vd encoder_grads = cvae.encoder().grads(), decoder_grads = cvae.decoder().grads();
  expect_gradient(loss, cvae.encoder().params().data(), cvae.encoder().params().size(), encoder_grads.data(), "encoder");
  expect_gradient(loss, cvae.decoder().params().data(), cvae.decoder().params().size(), decoder_grads.data(), "decoder");
}

TEST(GradientCheck, TwinCriticActionGradient) {
  Rng rng(5);
  TwinCritic<double> critic(4, 2, {8, 8});
  critic.q1().init(rng);
  critic.q2().init(rng);
  auto ws = critic.workspace(3);
  Md state = random_matrix(rng, 4, 3), action = random_matrix(rng, 2, 3);
  for (int head = 0; head < 2; ++head) {
    auto loss = [&] {
      critic.forward(state, action, ws);
      return critic.q(head, ws).sum();
    };
    loss();
    const Md grad = critic.action_gradient(head, Md::Ones(1, 3), ws);
    expect_gradient(loss, action.data(), action.size(), grad.data(), "dQ/da head " + std::to_string(head));
  }
  critic.forward(state, action, ws);
  for (int b = 0; b < 3; ++b) EXPECT_EQ(ws.min_q(0, b), std::min(critic.q(0, ws)(0, b), critic.q(1, ws)(0, b)));
}

TEST(GradientCheck, PerturbationActorAndItsBound) {
  Rng rng(6);
  PerturbationActor<double> actor(4, 3, {8, 8}, 0.05);
  actor.net().init(rng);
  auto ws = actor.workspace(40);
  // Actions near the edges so that some perturbations are cut by the clamp.
  Md state = random_matrix(rng, 4, 40), action = random_matrix(rng, 3, 40, 2.0).array().tanh(), c = random_matrix(rng, 3, 40);
  auto loss = [&] { return (actor.forward(state, action, ws).array() * c.array()).sum(); };
  loss();
  actor.net().zero_grad();
  actor.backward(c, ws);
  const Vd grads = actor.net().grads();
  expect_gradient(loss, actor.net().params().data(), actor.net().params().size(), grads.data(), "perturbation params");
  // Whatever the weights, the correction stays within the scale and the action within [-1, 1].
  actor.net().params() *= 50.0;
  const Md out = actor.forward(state, action, ws);
  EXPECT_LE((out - action).cwiseAbs().maxCoeff(), 0.05 + 1e-12);
  EXPECT_LE(out.cwiseAbs().maxCoeff(), 1.0);
  EXPECT_GT((out - action).cwiseAbs().maxCoeff(), 0.04);  // and it does move them
}

TEST(Adam, MatchesHandComputedSteps) {
  Adam<double> adam(0.1, 1);
  Vd p = Vd::Constant(1, 1.0);
  adam.update(p, Vd::Constant(1, 0.5));
  const double p1 = 1.0 - 0.1 * 0.5 / (0.5 + 1e-8);  // first step: m_hat = g, v_hat = g^2
  EXPECT_NEAR(p[0], p1, 1e-15);
  adam.update(p, Vd::Constant(1, -0.25));
  // m = 0.02, v = 0.00031225; m_hat = 0.02 / 0.19, v_hat = 0.00031225 / 0.001999
  EXPECT_NEAR(p[0], p1 - 0.1 * (0.02 / 0.19) / (std::sqrt(0.00031225 / 0.001999) + 1e-8), 1e-12);
  EXPECT_NEAR(p[0], 0.873366, 1e-6);
  EXPECT_EQ(adam.step, 2);
}

TEST(Optim, ClipGradNormAndPolyak) {
  Vd g(2);
  g << 3, 4;
  EXPECT_DOUBLE_EQ(clip_grad_norm(g, 1.0), 5.0);
  EXPECT_NEAR(g.norm(), 1.0, 1e-6);
  Vd small(2);
  small << 0.3, 0.4;
  clip_grad_norm(small, 1.0);
  EXPECT_DOUBLE_EQ(small[0], 0.3);
  Vd target = Vd::Zero(2), source = Vd::Ones(2);
  polyak_update(target, source, 0.005);
  EXPECT_DOUBLE_EQ(target[0], 0.005);
}

// y = sin(2x) on [-1, 1] with a small MLP; returns the loss of each step.
std::vector<float> train_regression(Mlp<float>& net, Adam<float>& adam, Rng& rng, int steps) {
  auto ws = net.workspace(64);
  Matrix<float> x(1, 64), y(1, 64), grad;
  std::vector<float> losses;
  for (int s = 0; s < steps; ++s) {
    for (int i = 0; i < 64; ++i) {
      x(0, i) = static_cast<float>(rng.uniform(-1, 1));
      y(0, i) = std::sin(2 * x(0, i));
    }
    losses.push_back(mse_loss<float>(net.forward(x, ws), y, grad));
    net.zero_grad();
    net.backward(x, grad, ws);
    adam.update(net.params(), net.grads());
  }
  return losses;
}

TEST(Training, SmallRegressionReachesAStatedLoss) {
  Rng rng(6);
  Mlp<float> net({1, 32, 32, 1});
  net.init(rng);
  Adam<float> adam(1e-2, net.params().size());
  const std::vector<float> losses = train_regression(net, adam, rng, 600);
  float tail = 0;
  for (int i = 0; i < 50; ++i) tail += losses[losses.size() - 1 - i] / 50;
  EXPECT_GT(losses.front(), 0.1f);
  EXPECT_LT(tail, 2e-3f);  // the stated target: mean squared error below 0.002
}

// Equal contents make equal files, whatever order the scalars map was filled in.
TEST(Checkpoint, EqualCheckpointsAreEqualFiles) {
  testing::TempDir dir;
  Checkpoint forward, backward;
  for (int i = 0; i < 64; ++i) (*forward.mutable_scalars())["scalar/" + std::to_string(i)] = i;
  for (int i = 63; i >= 0; --i) (*backward.mutable_scalars())["scalar/" + std::to_string(i)] = i;
  save_checkpoint(dir.file("forward"), forward);
  save_checkpoint(dir.file("backward"), backward);
  EXPECT_TRUE(testing::read_bytes(dir.file("forward")) == testing::read_bytes(dir.file("backward")));
}

TEST(Checkpoint, RoundTripResumesBitIdentically) {
  testing::TempDir dir;
  auto fresh = [] {
    Rng rng(7);
    Mlp<float> net({1, 16, 1});
    net.init(rng);
    return std::make_pair(net, rng);
  };
  auto [straight, straight_rng] = fresh();
  Adam<float> straight_adam(1e-2, straight.params().size());
  train_regression(straight, straight_adam, straight_rng, 40);

  auto [first, first_rng] = fresh();
  Adam<float> first_adam(1e-2, first.params().size());
  train_regression(first, first_adam, first_rng, 20);
  Checkpoint c;
  c.set_step(20);
  put_tensor(c, "net", first.params());
  put_adam(c, "net", first_adam);
  put_rng(c, first_rng);
  save_checkpoint(dir.file("ckpt"), c);

  auto [resumed, resumed_rng] = fresh();
  Adam<float> resumed_adam(1e-2, resumed.params().size());
  const Checkpoint loaded = load_checkpoint(dir.file("ckpt"));
  EXPECT_EQ(loaded.step(), 20);
  get_tensor(loaded, "net", resumed.params());
  get_adam(loaded, "net", resumed_adam);
  get_rng(loaded, resumed_rng);
  train_regression(resumed, resumed_adam, resumed_rng, 20);
  EXPECT_TRUE(resumed.params() == straight.params());
  EXPECT_TRUE(resumed_adam.m == straight_adam.m);

  Mlp<float> other({1, 8, 1});
  EXPECT_THAT(testing::error_of([&] { get_tensor(loaded, "net", other.params()); }), ::testing::HasSubstr("'net' has"));
  EXPECT_THAT(testing::error_of([&] { get_tensor(loaded, "actor", other.params()); }), ::testing::HasSubstr("no tensor 'actor'"));
  std::string bytes = testing::read_bytes(dir.file("ckpt"));
  bytes[bytes.size() / 2] ^= 1;
  testing::write_bytes(dir.file("bad"), bytes);
  EXPECT_THAT(testing::error_of([&] { load_checkpoint(dir.file("bad")); }), ::testing::HasSubstr("checksum mismatch"));
}

}  // namespace
}  // namespace poce::nn
