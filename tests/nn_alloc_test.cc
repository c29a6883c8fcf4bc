// A critic and an actor update of POCE's shape allocate nothing once their buffers exist:
// every malloc of the process is counted while the steps run (apart: those inside oneDNN's
// execute, its own per-call bookkeeping, which no user-side setting avoids).
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <string>
#include <vector>
#include <cstdlib>

#include "nn/losses.h"
#include "tests/test_util.h"
#include "nn/bf16_kernels.h"
#include "nn/matmul.h"
#include "nn/optim.h"
#include "nn/policy.h"
#include "nn/twin_critic.h"
#include "shared/workers.h"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0}, g_onednn_allocations{0};
void count() {
  if (g_counting) ++(poce::nn::inside_onednn_execute() ? g_onednn_allocations : g_allocations);
}
}  // namespace

extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* malloc(size_t n) {
  count();
  return __libc_malloc(n);
}
void* calloc(size_t n, size_t size) {
  count();
  return __libc_calloc(n, size);
}
void* realloc(void* p, size_t n) {
  count();
  return __libc_realloc(p, n);
}
}

namespace poce::nn {
namespace {

// A critic and an actor step at POCE's public sizes (256 wide), or the studies' (128).
struct Steps {
  explicit Steps(int threads, int width = 256) : workers(threads), hidden{width, width, width} { init(); }
  Workers workers;
  static constexpr int kBatch = 256, kObs = 45, kAct = 2;
  std::vector<int> hidden;
  TanhGaussianPolicy<float> actor{kObs, kAct, hidden};
  TwinCritic<float> critic{kObs, kAct, hidden}, target{kObs, kAct, hidden};
  TanhGaussianPolicy<float>::Workspace actor_ws = actor.workspace(kBatch);
  TwinCritic<float>::Workspace critic_ws = critic.workspace(kBatch), target_ws = target.workspace(kBatch);
  Adam<float> actor_adam{5e-5, actor.net().params().size()};
  Adam<float> q1_adam{1e-4, critic.q1().params().size()}, q2_adam{1e-4, critic.q2().params().size()};
  Matrix<float> obs, next_obs, action, reward, y, grad1, grad2, d_log_prob;
  Rng rng{1};

  void init() {
    for (auto* net : {&actor.net(), &critic.q1(), &critic.q2()}) net->init(rng);
    target.q1().params() = critic.q1().params();
    target.q2().params() = critic.q2().params();
    for (auto* m : {&obs, &next_obs}) m->setRandom(kObs, kBatch);
    action.setRandom(kAct, kBatch);
    reward.setRandom(1, kBatch);
    y.resize(1, kBatch);
    grad1.resize(1, kBatch);
    grad2.resize(1, kBatch);
    d_log_prob.resize(1, kBatch);
  }

  void fill_noise() {
    for (Eigen::Index i = 0; i < actor_ws.eps.size(); ++i) actor_ws.eps.data()[i] = static_cast<float>(rng.normal());
  }

  void critic_step() {
    fill_noise();
    actor.sample(next_obs, actor_ws);
    target.forward(next_obs, actor_ws.action, target_ws);
    y = reward + 0.99f * (target_ws.min_q - 0.2f * actor_ws.log_prob);
    critic.forward(obs, action, critic_ws);
    mse_loss<float>(critic.q(0, critic_ws), y, grad1);
    mse_loss<float>(critic.q(1, critic_ws), y, grad2);
    // The two heads update on separate threads.
    auto head1 = [&] {
      critic.q1().zero_grad();
      critic.q1().backward(critic_ws.input, grad1, critic_ws.q1);
      clip_grad_norm(critic.q1().grads(), 40.0f);
      q1_adam.update(critic.q1().params(), critic.q1().grads());
      polyak_update(target.q1().params(), critic.q1().params(), 0.005f);
    };
    auto head2 = [&] {
      critic.q2().zero_grad();
      critic.q2().backward(critic_ws.input, grad2, critic_ws.q2);
      q2_adam.update(critic.q2().params(), critic.q2().grads());
    };
    workers.run(head1, head2);
  }

  void actor_step() {
    fill_noise();
    actor.sample(obs, actor_ws);
    critic.forward(obs, actor_ws.action, critic_ws);
    grad1.setConstant(-1.0f / kBatch);
    const Matrix<float>& dq_da = critic.action_gradient(0, grad1, critic_ws);
    d_log_prob.setConstant(0.2f / kBatch);
    actor.net().zero_grad();
    actor.backward(obs, dq_da, d_log_prob, actor_ws);
    actor_adam.update(actor.net().params(), actor.net().grads());
  }
};

// Allocations during three critic and actor steps after a warm-up (thread pools, first-use
// buffers), and the bf16 GEMMs and weight packs run meanwhile.
struct Counted {
  long allocations = 0, onednn_allocations = 0;
  std::array<long, kGemmOutputs> gemms{};
  long packs = 0;
};
Counted allocations_in_steps(Steps& steps) {
  steps.critic_step();
  steps.actor_step();
  std::array<uint64_t, kGemmOutputs> runs{};
  for (int o = 0; o < kGemmOutputs; ++o) runs[o] = Bf16Gemm::runs(static_cast<GemmOutput>(o));
  const uint64_t packs = PackedOperand::packs();
  g_allocations = 0;
  g_onednn_allocations = 0;
  g_counting = true;
  for (int i = 0; i < 3; ++i) {
    steps.critic_step();
    steps.actor_step();
  }
  g_counting = false;
  Counted c;
  c.allocations = g_allocations.load();
  c.onednn_allocations = g_onednn_allocations.load();
  for (int o = 0; o < kGemmOutputs; ++o) c.gemms[o] = static_cast<long>(Bf16Gemm::runs(static_cast<GemmOutput>(o)) - runs[o]);
  c.packs = static_cast<long>(PackedOperand::packs() - packs);
  return c;
}

TEST(NoAllocation, CriticAndActorStepsAllocateNothing) {
  for (int threads : {1, 2}) {
    Steps steps(threads);
    EXPECT_EQ(allocations_in_steps(steps).allocations, 0) << threads << " threads";
  }
}

// The bf16 path: nothing of ours allocates, only oneDNN inside the GEMMs and packs it ran; on
// oneDNN's GEMMs in every form, and where the CPU runs it, with our kernels for the backward.
TEST(NoAllocation, Bf16StepsAllocateOnlyInsideOneDnnsExecute) {
  POCE_SKIP_WITHOUT_BF16();
  set_default_precision(Precision::kBf16);
  std::vector<bool> engines = {false};
  if (kernels::available()) engines.push_back(true);
  for (bool ours : engines) {
    kernels::set_enabled(ours);
    for (int threads : {1, 2}) {
      Steps steps(threads, ours ? 128 : 256);  // our kernels run networks up to 128 wide
      ASSERT_TRUE(steps.actor.net().bf16());
      ASSERT_EQ(steps.actor.net().own_kernels(), ours);
      const Counted c = allocations_in_steps(steps);
      for (int o = 0; o < kGemmOutputs; ++o) {
        // our kernels leave oneDNN the forward's forms, and no weight gradient (kAccumulate)
        if (!ours || o != static_cast<int>(GemmOutput::kAccumulate)) EXPECT_GT(c.gemms[o], 0) << "output form " << o;
        else EXPECT_EQ(c.gemms[o], 0) << "output form " << o << " on our kernels";
      }
      EXPECT_GT(c.packs, 0);  // the weights packed after each optimiser step
      EXPECT_EQ(c.allocations, 0) << threads << " threads, our kernels " << ours;
      EXPECT_GT(c.onednn_allocations, 0) << "the counter tells oneDNN's own apart";
    }
  }
  kernels::set_enabled(kernels::available());
  set_default_precision(Precision::kFp32);
}

TEST(NoAllocation, TheCounterSeesAnAllocation) {
  g_allocations = 0;
  g_counting = true;
  Matrix<float> m(300, 300);  // a heap allocation the counter must see
  g_counting = false;
  EXPECT_GE(g_allocations.load(), 1);
  EXPECT_EQ(m.size(), 90000);
}

}  // namespace
}  // namespace poce::nn
