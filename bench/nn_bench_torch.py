#!/usr/bin/python3
"""The computations of bench/nn_bench.cc in PyTorch, the peer (OSRL, OmniSafe and the public
POCE code are PyTorch). Prints "name threads seconds_per_step gflops" lines."""
import statistics
import sys
import time

import torch


def median_seconds(repeats, body):
    for _ in range(3):
        body()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        body()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def mlp(sizes):
    layers = []
    for i in range(len(sizes) - 1):
        layers.append(torch.nn.Linear(sizes[i], sizes[i + 1]))
        if i + 2 < len(sizes):
            layers.append(torch.nn.ReLU())
    return torch.nn.Sequential(*layers)


def flops_per_sample(sizes):
    return sum(2.0 * sizes[i] * sizes[i + 1] for i in range(len(sizes) - 1))


def main():
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    blas = [line for line in open("/proc/self/maps") if "blas" in line]
    print("# BLAS loaded:", sorted({line.split()[-1] for line in blas}), file=sys.stderr)
    torch.manual_seed(0)
    for threads in (1, 2):
        torch.set_num_threads(threads)
        for n in (256, 750):
            a, b = torch.rand(n, n), torch.rand(n, 256)
            s = median_seconds(repeats, lambda: torch.mm(a, b))
            print(f"gemm_{n}x{n}x256 {threads} {s:.6e} {2.0 * n * n * 256 / s / 1e9:.2f}")

        sizes = [45, 256, 256, 256, 2]
        net = mlp(sizes)
        x = torch.rand(256, 45, requires_grad=True)
        dy = torch.rand(256, 2)

        def mlp_step():
            net.zero_grad()
            x.grad = None
            net(x).backward(dy)

        s = median_seconds(repeats, mlp_step)
        print(f"mlp_fwd_bwd_b256 {threads} {s:.6e} {3 * flops_per_sample(sizes) * 256 / s / 1e9:.2f}")

        batch, samples, obs, act = 256, 30, 45, 2
        csizes = [obs + act, 256, 256, 256, 1]
        q1, q2 = mlp(csizes), mlp(csizes)
        state, action, y = torch.rand(batch, obs), torch.rand(batch, act), torch.rand(batch, 1)
        state_rep = state.repeat(samples, 1)
        action_rep = torch.rand(batch * samples, act)
        log_density = torch.zeros(batch, samples)

        def critic_step():
            loss = 0
            for q in (q1, q2):
                q.zero_grad()
                qd = q(torch.cat([state, action], 1))
                qs = q(torch.cat([state_rep, action_rep], 1)).view(samples, batch).t()
                loss = loss + torch.nn.functional.mse_loss(qd, y) + (torch.logsumexp(qs - log_density, 1) - qd[:, 0]).mean()
            loss.backward()

        s = median_seconds(repeats, critic_step)
        print(f"critic_cql_update {threads} {s:.6e} {2 * 3 * flops_per_sample(csizes) * batch * (samples + 1) / s / 1e9:.2f}")


if __name__ == "__main__":
    main()
