#!/usr/bin/python3
"""One POCE update at the public configuration in PyTorch, the same work as
trainer/algorithms/poce/poce.cc (CVAE; the actor once per state for its N samples; reward
twin critic with CQL's 30 samples; cumulative and increment twin critics with policy OOD
actions at s and s' and CVAE pseudo targets; the constraint check; the actor through the
chosen critic; Polyak targets). Prints seconds per update at
1 and 2 threads, in fp32 and inside bf16 autocast (PyTorch's oneDNN path): "precision threads
seconds"."""
import copy
import statistics
import sys
import time

import torch
import torch.nn as nn

B, N, OBS, ACT, K = 256, 10, 44, 2, 1
S = OBS + K


def mlp(sizes, out_act=None):
    layers = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i + 2 < len(sizes):
            layers.append(nn.ReLU())
    if out_act:
        layers.append(out_act)
    return nn.Sequential(*layers)


class Twin(nn.Module):
    def __init__(self):
        super().__init__()
        self.q1, self.q2 = mlp([S + ACT, 256, 256, 256, 1]), mlp([S + ACT, 256, 256, 256, 1])

    def forward(self, s, a):
        x = torch.cat([s, a], 1)
        return self.q1(x), self.q2(x)


actor = mlp([S, 256, 256, 256, 2 * ACT])
encoder, decoder = mlp([S + ACT, 750, 750, 4 * ACT]), mlp([S + 2 * ACT, 750, 750, ACT], nn.Tanh())
reward, costs = Twin(), [Twin() for _ in range(2 * K)]
reward_t, costs_t = copy.deepcopy(reward), [copy.deepcopy(c) for c in costs]
opt_actor = torch.optim.Adam(actor.parameters(), 5e-5)
opt_cvae = torch.optim.Adam(list(encoder.parameters()) + list(decoder.parameters()), 1e-3)
opt_reward = torch.optim.Adam(reward.parameters(), 1e-4)
opt_costs = [torch.optim.Adam(c.parameters(), 1e-4) for c in costs]


def sample(s, repeats=1):  # the actor runs once per state; its output serves `repeats` samples
    out = actor(s).repeat(repeats, 1)
    mean, log_std = out[:, :ACT], out[:, ACT:].clamp(-20, 2)
    std = log_std.exp()
    u = mean + std * torch.randn_like(mean)
    a = torch.tanh(u)
    logp = (-0.5 * ((u - mean) / std) ** 2 - log_std - 0.9189385).sum(1) - (2 * (0.6931 - u - nn.functional.softplus(-2 * u))).sum(1)
    return a, logp


def update(s, a, r, c, d, s2, nt):
    # CVAE
    e = encoder(torch.cat([s, a], 1))
    mean, log_std = e[:, :2 * ACT], e[:, 2 * ACT:].clamp(-4, 15)
    z = mean + log_std.exp() * torch.randn_like(mean)
    recon = decoder(torch.cat([s, z], 1))
    kl = (-0.5 * (1 + 2 * log_std - mean ** 2 - (2 * log_std).exp())).mean()
    opt_cvae.zero_grad()
    (nn.functional.mse_loss(recon, a) + 0.5 * kl).backward()
    opt_cvae.step()
    s_rep, s2_rep = s.repeat(N, 1), s2.repeat(N, 1)
    with torch.no_grad():
        a2, logp2 = sample(s2)
        a_rep, logp_rep = sample(s, N)
        a2_rep, logp2_rep = sample(s2, N)
        t1, t2 = reward_t(s2, a2)
        y = r + 0.99 * nt * (torch.min(t1, t2)[:, 0] - 0.2 * logp2)
    # Reward critic: MSE + CQL
    q1, q2 = reward(s, a)
    uni = torch.rand(N * B, ACT) * 2 - 1
    s3 = torch.cat([s_rep, s_rep, s_rep])
    a3 = torch.cat([uni, a_rep, a2_rep])
    dens = torch.cat([torch.full((N * B,), ACT * -0.6931), logp_rep, logp2_rep]).view(3 * N, B).t()
    c1, c2 = reward(s3, a3)
    loss = 0
    for q, qs in ((q1, c1), (q2, c2)):
        lse = torch.logsumexp(qs.view(3 * N, B).t() - dens, 1)
        loss = loss + nn.functional.mse_loss(q[:, 0], y) + (lse - q[:, 0]).mean()
    opt_reward.zero_grad()
    loss.backward()
    nn.utils.clip_grad_norm_(reward.parameters(), 40)
    opt_reward.step()
    # Cost critics
    s_ood = torch.cat([s_rep, s2_rep])
    a_ood = torch.cat([a_rep, a2_rep])
    with torch.no_grad():
        zp = torch.randn(2 * N * B, 2 * ACT).clamp(-0.5, 0.5)
        a_cvae = decoder(torch.cat([s_ood, zp], 1))
    for i, (critic, target, opt) in enumerate(zip(costs, costs_t, opt_costs)):
        x = (d if i % 2 else c)[:, i // 2]
        with torch.no_grad():
            t1, t2 = target(s2, a2)
            yb = x + (1.0 if i % 2 else 0.99) * nt * torch.min(t1, t2)[:, 0]
            p1, p2 = critic(s_ood, a_cvae)
            yp = torch.min(p1, p2).view(2 * N, B)  # rows: N samples at s, then N at s'
            yp = torch.cat([yp[:N].max(0).values.repeat(N), yp[N:].max(0).values.repeat(N)])
        q1, q2 = critic(s, a)
        o1, o2 = critic(s_ood, a_ood)
        loss = sum(0.995 * nn.functional.mse_loss(q[:, 0], yb) + 0.005 * nn.functional.mse_loss(o[:, 0], yp) for q, o in ((q1, o1), (q2, o2)))
        opt.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(critic.parameters(), 40)
        opt.step()
    # Constraint check and actor
    a_pi, logp_pi = sample(s)
    with torch.no_grad():
        checks = [torch.min(*critic(s, a_pi)).max().item() for critic in costs]
    critic, sign = (reward, -1.0) if checks[0] <= 5 and checks[1] <= 0.8 else (costs[1], 1.0)
    loss = (0.2 * logp_pi + sign * torch.min(*critic(s, a_pi))[:, 0]).mean()
    opt_actor.zero_grad()
    loss.backward()
    opt_actor.step()
    with torch.no_grad():
        for net, tgt in [(reward, reward_t)] + list(zip(costs, costs_t)):
            for p, pt in zip(net.parameters(), tgt.parameters()):
                pt.mul_(0.995).add_(0.005 * p)


def main():
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    torch.manual_seed(0)
    batch = (torch.rand(B, S), torch.rand(B, ACT) * 2 - 1, torch.rand(B), torch.rand(B, K), torch.rand(B, K), torch.rand(B, S), torch.ones(B))
    for precision in ("fp32", "bf16"):
        for threads in (1, 2):
            torch.set_num_threads(threads)
            # The cast cache breaks backward when weights are first cast under no_grad.
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=precision == "bf16", cache_enabled=False):
                for _ in range(2):
                    update(*batch)
                times = []
                for _ in range(repeats):
                    start = time.perf_counter()
                    update(*batch)
                    times.append(time.perf_counter() - start)
            print(precision, threads, statistics.median(times), flush=True)


if __name__ == "__main__":
    main()
