// The network core's speed on the sizes POCE uses, with the machine's measured GEMM peak:
// prints one line per measurement, "name threads seconds_per_step gflops".
// bench/nn_vs_torch.sh runs it beside the same computations in PyTorch.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>

#include "bench/bench_util.h"
#include "nn/losses.h"
#include "nn/mlp.h"
#include "nn/twin_critic.h"
#include "shared/workers.h"

using namespace poce;
using namespace poce::nn;

namespace {

using bench::median_seconds;

void report(const char* name, int threads, double seconds, double flops) {
  std::printf("%-28s %d %.6e %.2f\n", name, threads, seconds, flops / seconds / 1e9);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Network-core step times and GEMM peak"};
  int repeats = 20;
  app.add_option("--repeats", repeats, "Timed repetitions (median)")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  Rng rng(1);

  // GEMM peak at these sizes: one product per thread, the threads working at once.
  for (int threads : {1, 2}) {
    Workers workers(threads);
    for (int n : {256, 750}) {
      Matrix<float> a = Matrix<float>::Random(n, n), b1 = Matrix<float>::Random(n, 256), b2 = b1, c1(n, 256), c2(n, 256);
      auto one = [&] { c1.noalias() = a * b1; };
      auto two = [&] { c2.noalias() = a * b2; };
      const double s = median_seconds(repeats, [&] {
        if (threads == 1) one();
        else workers.run(one, two);
      });
      report(n == 256 ? "gemm_256x256x256" : "gemm_750x750x256", threads, s, threads * 2.0 * n * n * 256);
    }
  }

  // 1. forward + backward of [45] -> 256 -> 256 -> 256 -> [2] at batch 256 (with input gradient).
  {
    Mlp<float> net({45, 256, 256, 256, 2});
    net.init(rng);
    auto ws = net.workspace(256);
    Matrix<float> x = Matrix<float>::Random(45, 256), dy = Matrix<float>::Random(2, 256);
    const double s = median_seconds(repeats, [&] {
      net.forward(x, ws);
      net.zero_grad();
      net.backward(x, dy, ws, true);
    });
    report("mlp_fwd_bwd_b256", 1, s, 3 * net.flops_per_sample() * 256);
  }

  // 2. The reward critic's CQL update: twin heads on 256 data actions and 30 x 256 sampled
  //    ones (10 uniform, 10 policy at s, 10 policy at s'), MSE + logsumexp penalty, backward.
  for (int threads : {1, 2}) {
    Workers workers(threads);
    const int batch = 256, samples = 30, obs = 45, act = 2;
    TwinCritic<float> critic(obs, act, {256, 256, 256});
    critic.q1().init(rng);
    critic.q2().init(rng);
    auto data_ws = critic.workspace(batch), sample_ws = critic.workspace(batch * samples);
    Matrix<float> s = Matrix<float>::Random(obs, batch), a = Matrix<float>::Random(act, batch), y = Matrix<float>::Random(1, batch);
    Matrix<float> s_rep(obs, batch * samples), a_rep = Matrix<float>::Random(act, batch * samples);
    for (int k = 0; k < samples; ++k) s_rep.middleCols(k * batch, batch) = s;
    Matrix<float> log_density = Matrix<float>::Zero(samples, batch);
    critic.forward(s, a, data_ws);
    critic.forward(s_rep, a_rep, sample_ws);
    struct Head {
      Matrix<float> grad_data, grad_samples, grad_lse, q_samples, grad_cql_data, grad_all;
    } heads[2];
    auto head_step = [&](int h) {
      Head& hd = heads[h];
      auto& net = critic.head(h);
      auto& dws = h == 0 ? data_ws.q1 : data_ws.q2;
      auto& sws = h == 0 ? sample_ws.q1 : sample_ws.q2;
      const Matrix<float>& qd = net.forward(data_ws.input, dws);
      const Matrix<float>& qs = net.forward(sample_ws.input, sws);
      mse_loss<float>(qd, y, hd.grad_data);
      hd.q_samples = Eigen::Map<const Matrix<float>>(qs.data(), batch, samples).transpose();
      cql_penalty<float>(hd.q_samples, log_density, qd, hd.grad_lse, hd.grad_cql_data);
      hd.grad_data += hd.grad_cql_data;
      hd.grad_samples = Eigen::Map<const Matrix<float>>(Matrix<float>(hd.grad_lse.transpose()).data(), 1, batch * samples);
      net.zero_grad();
      net.backward(data_ws.input, hd.grad_data, dws);
      net.backward(sample_ws.input, hd.grad_samples, sws);
    };
    auto h0 = [&] { head_step(0); };
    auto h1 = [&] { head_step(1); };
    const double sec = median_seconds(repeats, [&] { workers.run(h0, h1); });
    report("critic_cql_update", threads, sec, 2 * 3 * critic.q1().flops_per_sample() * batch * (samples + 1));
  }
  return 0;
}
