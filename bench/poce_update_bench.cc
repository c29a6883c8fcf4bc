// POCE update steps per second at the public configuration (obs 44 + M, 2 actions, one
// cost, batch 256, hidden 256x3, CVAE 750x2, 10 samples) or given sizes, at each matrix
// precision, with the FLOPs of one update counted analytically against the GEMM peak of that
// precision (Eigen fp32, oneDNN bf16) measured in the same run.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "shared/workers.h"
#include "trainer/algorithms/poce/poce.h"
#include "nn/bf16_kernels.h"
#include "nn/matmul.h"

using namespace poce;
using namespace poce::trainer;

namespace {

// The FLOPs of one update by stage (Poce::StageSeconds's), counted analytically.
struct StageFlops {
  double behaviour_model, samples, reward_critic, cost_critics, check, actor;
  double total() const { return behaviour_model + samples + reward_critic + cost_critics + check + actor; }
};

StageFlops flops_per_update(const PoceConfig& c, int state_dim, int act, int costs) {
  auto mlp = [](std::vector<int> sizes) {
    double f = 0;
    for (size_t l = 0; l + 1 < sizes.size(); ++l) f += 2.0 * sizes[l] * sizes[l + 1];
    return f;
  };
  auto with = [](int in, std::vector<int> h, int out) {
    h.insert(h.begin(), in);
    h.push_back(out);
    return h;
  };
  const double B = c.batch, N = c.samples, K = costs;
  const double fa = mlp(with(state_dim, c.hidden, 2 * act)), fq = mlp(with(state_dim + act, c.hidden, 1));
  // CVAE: latent 2 * act, encoder out mean and log-std.
  const double fe = mlp(with(state_dim + act, c.cvae_hidden, 4 * act)), fd = mlp(with(state_dim + 2 * act, c.cvae_hidden, act));
  StageFlops f;
  f.behaviour_model = 3 * (fe + fd) * B;                 // CVAE forward + backward
  f.samples = fa * 3 * B;                               // the actor at s' and, once per state for its N samples, at s and s'
  f.reward_critic = 2 * fq * B + 2 * 3 * fq * (B + 3 * N * B);  // target; twin critic with 30 CQL samples
  f.cost_critics = fd * 2 * N * B +                      // CVAE actions for the pseudo targets
                   2 * K * (2 * fq * B + 2 * fq * 2 * N * B + 2 * 3 * fq * (B + 2 * N * B));
  f.check = 2 * K * 2 * fq * B + fa * B;                 // the cost critics at pi(s)
  f.actor = 2 * 3 * fq * B + 3 * fa * B;                 // actor through the chosen critic
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"POCE update rate at the public configuration"};
  int repeats = 5;
  std::vector<std::string> precisions{"fp32", "bf16"};
  std::vector<int> hidden{256, 256, 256}, cvae_hidden{750, 750}, thread_counts{1, 2};
  std::vector<std::string> engines{nn::kernels::available() ? "ours" : "onednn"};
  app.add_option("--repeats", repeats, "Timed updates (median)")->capture_default_str();
  app.add_option("--precision", precisions, "Matrix precisions to time: fp32, bf16, auto")->delimiter(',')->capture_default_str();
  app.add_option("--hidden", hidden, "Hidden sizes of actor and critics")->delimiter(',')->capture_default_str();
  app.add_option("--cvae-hidden", cvae_hidden, "Hidden sizes of the CVAE")->delimiter(',')->capture_default_str();
  app.add_option("--threads", thread_counts, "Thread counts to time (one profile per count: perf record --threads 1)")
      ->delimiter(',')->check(CLI::Range(1, 256))->capture_default_str();
  app.add_option("--engines", engines, "bf16 matrix engines to time: onednn, ours (nn/bf16_kernels.h, where the CPU runs them)")
      ->delimiter(',')->check(CLI::IsMember({"onednn", "ours"}))->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (std::count(engines.begin(), engines.end(), "ours") > 0 && !nn::kernels::available()) {
    std::fprintf(stderr, "--engines ours: our bf16 kernels do not run on this CPU (oneDNN ISA %s)\n", nn::matmul_isa().c_str());
    return 2;
  }
  std::printf("oneDNN ISA: %s (native bf16: %s)\n", nn::matmul_isa().c_str(), nn::native_bf16() ? "yes" : "no");
  const int obs = 44, act = 2, costs = 1;
  for (const std::string& flag : precisions)
  for (const std::string& engine : engines)
  for (int threads : thread_counts) {
    const nn::Precision precision = nn::parse_precision(flag);
    if (precision == nn::Precision::kFp32 && engine != engines.front()) continue;  // one fp32 engine
    nn::kernels::set_enabled(engine == "ours");
    nn::set_default_precision(precision);
    PoceConfig c;
    c.threads = threads;
    c.hidden = hidden;
    c.cvae_hidden = cvae_hidden;
    Poce poce(c, obs, act, costs, 1);
    Batch b(c.batch, obs, act, costs);
    for (auto* m : {&b.state, &b.next_state, &b.action, &b.reward, &b.cost, &b.increment}) m->setRandom();
    b.action = b.action.array().tanh();
    b.not_terminal.setOnes();
    for (int i = 0; i < 2; ++i) poce.update(b);  // warm-up: first touch of every buffer
    std::vector<double> t;
    const Poce::StageSeconds before = poce.stage_seconds();
    for (int i = 0; i < repeats; ++i) {
      const auto start = std::chrono::steady_clock::now();
      poce.update(b);
      t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
    std::sort(t.begin(), t.end());
    const Poce::StageSeconds after = poce.stage_seconds();
    const StageFlops stage_flops = flops_per_update(c, obs + costs, act, costs);
    const double s = t[t.size() / 2], flops = stage_flops.total();
    // The peak: independent 256-sized GEMMs at this precision, one per thread.
    Workers workers(threads);
    nn::Matrix<float> a = nn::Matrix<float>::Random(256, 256), x1 = nn::Matrix<float>::Random(256, 2560), x2 = x1, y1(256, 2560), y2(256, 2560);
    std::vector<uint16_t> a16(a.size()), x16(x1.size());
    nn::to_bf16(a.data(), a16.data(), a16.size());
    nn::to_bf16(x1.data(), x16.data(), x16.size());
    std::vector<nn::Bf16Gemm> gemms;
    if (precision == nn::Precision::kBf16)
      for (int t = 0; t < 2; ++t) gemms.emplace_back(256, 2560, 256, false, false, nn::GemmOutput::kStore);
    auto multiply = [&](int t, nn::Matrix<float>& x, nn::Matrix<float>& y) {
      if (gemms.empty()) y.noalias() = a * x;
      else gemms[t].run(a16.data(), x16.data(), y.data());
    };
    auto g1 = [&] { multiply(0, x1, y1); };
    auto g2 = [&] { multiply(1, x2, y2); };
    double best = 1e9;
    for (int i = 0; i < 10; ++i) {
      const auto start = std::chrono::steady_clock::now();
      if (threads == 1) g1();
      else workers.run(g1, g2);
      best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
    const double peak = threads * 2.0 * 256 * 256 * 2560 / best / 1e9;
    std::printf("%s, threads %d: %.3f s per update, %.2f updates/s, %.1f GFLOP per update, %.0f GFLOP/s = %.0f%% of the %.0f GFLOP/s %s GEMM peak%s\n",
                nn::precision_name(precision), threads, s, 1 / s, flops / 1e9, flops / s / 1e9, 100 * flops / s / 1e9 / peak, peak, nn::precision_name(precision),
                // after the figures, which bench/poce_vs_torch.sh reads by position from the line's start
                precision == nn::Precision::kFp32 ? "" : engine == "ours" ? "; backward: our kernels for networks up to 128 wide" : "; backward: oneDNN");
    // Per stage (the public code's components): mean time per update, its share, its GEMM peak share.
    const struct {
      const char* name;
      double Poce::StageSeconds::*seconds;
      double flops;
    } stages[] = {{"CVAE and policy samples", &Poce::StageSeconds::behaviour_model_and_samples, stage_flops.behaviour_model + stage_flops.samples},
                  {"reward critic", &Poce::StageSeconds::reward_critic, stage_flops.reward_critic},
                  {"cost critics", &Poce::StageSeconds::cost_critics, stage_flops.cost_critics},
                  {"constraint check", &Poce::StageSeconds::check, stage_flops.check},
                  {"actor", &Poce::StageSeconds::actor, stage_flops.actor},
                  {"targets (Polyak)", &Poce::StageSeconds::targets, 0.0}};
    double all = 0;
    for (const auto& stage : stages) all += after.*stage.seconds - before.*stage.seconds;
    for (const auto& stage : stages) {
      const double per = (after.*stage.seconds - before.*stage.seconds) / repeats;
      std::printf("  %-24s %7.2f ms  %3.0f%% of the update  %3.0f%% of the GEMM peak\n", stage.name, 1e3 * per,
                  100 * per * repeats / all, stage.flops > 0 ? 100 * stage.flops / per / 1e9 / peak : 0.0);
    }
  }
  return 0;
}
