#!/usr/bin/env python3
"""PyTorch peer of tmpd's temporal U-Net (issue 4).

Builds the same network as crates/tmpd-diffusion/src/model (MPD's temporal U-Net: base width 32,
dim_mults (1, 2, 4), two residual temporal blocks per level, GroupNorm(8), Mish, sinusoidal time
embedding; 996 674 parameters) in eager PyTorch on the CPU with 2 threads, and times

- forward at B = 50 and 70 under torch.no_grad(),
- the training step at B = 128, the same work as tmpd's `Trainer::train_step`: noising with
  start/goal inpainting, forward, MSE on the interior waypoints, backward, gradient-norm clip 1.0,
  Adam (lr 3e-4; PyTorch's fused CPU Adam, its fastest), EMA update (0.995),
- forward + backward alone at B = 128 (what tmpd's `network` bench calls a training step),

as medians after warm-up. With --ours (the default) it also builds and runs
`cargo run --release -p tmpd-diffusion --example network_timing` in the same run and prints a
markdown table with both, their ratio (PyTorch time / ours: our throughput relative to PyTorch's),
GFLOP/s and the fraction of the machine's FP32 peak.

FLOPs are counted analytically: 2 x MACs of every convolution, transposed convolution and linear
layer of one forward (from the layer shapes, with hooks); a training step counts 3 x forward
(backward ~ 2 x forward); norms, activations and the optimiser are not counted. The upsampling
transposed convolution is counted at its useful MACs (tmpd computes it as a convolution of the
zero-stuffed input, which does twice that). The same FLOP count is used for both implementations.

    python3 bench/peers/torch_unet.py [--no-ours] [--json OUT] [--forward-runs 30] [--train-runs 11] [--rounds 5]
    python3 bench/peers/torch_unet.py --weights models/dense2d.safetensors
"""

import argparse
import json
import math
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

THREADS = 2
# Must be set before torch starts its OpenMP pool.
os.environ.setdefault("OMP_NUM_THREADS", str(THREADS))
os.environ.setdefault("MKL_NUM_THREADS", str(THREADS))
# OpenMP's idle threads spin by default: fastest on an idle machine, but when another process holds
# a core a spinning thread waits at every barrier for a descheduled one and a 2-thread forward gets
# several times slower. --omp-passive makes them sleep instead (for a machine that is not idle).
if "--omp-passive" in sys.argv:
    os.environ["OMP_WAIT_POLICY"] = "PASSIVE"
# --avx2: both sides on 8-lane AVX2 vectors on an AVX-512 machine (what an AVX2 machine runs):
# PyTorch's ATen kernels and oneDNN's convolutions capped at AVX2, tmpd's kernels forced to AVX2.
if "--avx2" in sys.argv:
    os.environ["ATEN_CPU_CAPABILITY"] = "avx2"
    os.environ["ONEDNN_MAX_CPU_ISA"] = "AVX2"

import torch  # noqa: E402
from torch import nn  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
# tmpd's count (README, tested in tmpd-diffusion); the run also checks it against the example's.
OURS_PARAMS = 996_674

# ---------------------------------------------------------------------------------------------
# The network (names follow tmpd's weight names: downs.0.0.blocks.0.block.0.weight, ...)


class SinusoidalPosEmb(nn.Module):
    def __init__(self, dim):
        super().__init__()
        self.dim = dim

    def forward(self, t):
        half = self.dim // 2
        scale = math.log(10000) / (half - 1)
        freqs = torch.exp(torch.arange(half, device=t.device, dtype=torch.float32) * -scale)
        args = t.float()[:, None] * freqs[None, :]
        return torch.cat((args.sin(), args.cos()), dim=-1)


class Conv1dBlock(nn.Module):
    """Conv1d -> GroupNorm -> Mish."""

    def __init__(self, inp, out, kernel, groups):
        super().__init__()
        self.block = nn.Sequential(
            nn.Conv1d(inp, out, kernel, padding=kernel // 2), nn.GroupNorm(groups, out), nn.Mish()
        )

    def forward(self, x):
        return self.block(x)


class ResidualTemporalBlock(nn.Module):
    def __init__(self, inp, out, embed, kernel, groups):
        super().__init__()
        self.blocks = nn.ModuleList(
            [Conv1dBlock(inp, out, kernel, groups), Conv1dBlock(out, out, kernel, groups)]
        )
        self.time_mlp = nn.Sequential(nn.Mish(), nn.Linear(embed, out))
        self.residual_conv = nn.Conv1d(inp, out, 1) if inp != out else nn.Identity()

    def forward(self, x, t):
        h = self.blocks[0](x) + self.time_mlp(t)[:, :, None]
        h = self.blocks[1](h)
        return h + self.residual_conv(x)


class Downsample1d(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.conv = nn.Conv1d(c, c, 3, stride=2, padding=1)

    def forward(self, x):
        return self.conv(x)


class Upsample1d(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.conv = nn.ConvTranspose1d(c, c, 4, stride=2, padding=1)

    def forward(self, x):
        return self.conv(x)


class TemporalUnet(nn.Module):
    def __init__(self, state_dim=2, base_dim=32, dim_mults=(1, 2, 4), time_dim=32, kernel=5, groups=8):
        super().__init__()
        dims = [state_dim] + [m * base_dim for m in dim_mults]
        in_out = list(zip(dims[:-1], dims[1:]))
        e = time_dim
        self.time_mlp = nn.Sequential(
            SinusoidalPosEmb(e), nn.Linear(e, e * 4), nn.Mish(), nn.Linear(e * 4, e)
        )
        self.downs = nn.ModuleList()
        for i, (din, dout) in enumerate(in_out):
            last = i + 1 >= len(in_out)
            self.downs.append(
                nn.ModuleList(
                    [
                        ResidualTemporalBlock(din, dout, e, kernel, groups),
                        ResidualTemporalBlock(dout, dout, e, kernel, groups),
                        Downsample1d(dout) if not last else nn.Identity(),
                    ]
                )
            )
        mid = dims[-1]
        self.mid_block1 = ResidualTemporalBlock(mid, mid, e, kernel, groups)
        self.mid_block2 = ResidualTemporalBlock(mid, mid, e, kernel, groups)
        self.ups = nn.ModuleList()
        for din, dout in reversed(in_out[1:]):
            self.ups.append(
                nn.ModuleList(
                    [
                        ResidualTemporalBlock(dout * 2, din, e, kernel, groups),
                        ResidualTemporalBlock(din, din, e, kernel, groups),
                        Upsample1d(din),
                    ]
                )
            )
        self.final_conv = nn.Sequential(
            Conv1dBlock(base_dim, base_dim, kernel, groups), nn.Conv1d(base_dim, state_dim, 1)
        )

    def forward(self, x, t):
        """x: [B, H, d], t: [B] -> eps_hat [B, H, d]."""
        x = x.permute(0, 2, 1)
        temb = self.time_mlp(t)
        skips = []
        for res0, res1, down in self.downs:
            x = res1(res0(x, temb), temb)
            skips.append(x)
            x = down(x)
        x = self.mid_block2(self.mid_block1(x, temb), temb)
        for res0, res1, up in self.ups:
            x = torch.cat((x, skips.pop()), dim=1)
            x = up(res1(res0(x, temb), temb))
        return self.final_conv(x).permute(0, 2, 1)


# ---------------------------------------------------------------------------------------------
# FLOPs, peak, timing


def forward_flops(net, b, horizon=64):
    """2 x MACs of the conv / transposed conv / linear layers of one forward at batch b."""
    macs = [0]

    def hook(m, inp, out):
        if isinstance(m, nn.ConvTranspose1d):
            # Each input element meets every output channel at every tap.
            macs[0] += inp[0].numel() * m.out_channels * m.kernel_size[0] // m.groups
        elif isinstance(m, nn.Conv1d):
            macs[0] += out.numel() * (m.in_channels // m.groups) * m.kernel_size[0]
        elif isinstance(m, nn.Linear):
            macs[0] += out.numel() * m.in_features

    handles = [
        m.register_forward_hook(hook)
        for m in net.modules()
        if isinstance(m, (nn.Conv1d, nn.ConvTranspose1d, nn.Linear))
    ]
    with torch.no_grad():
        net(torch.zeros(b, horizon, 2), torch.zeros(b, dtype=torch.long))
    for h in handles:
        h.remove()
    return 2 * macs[0]


def fp32_peak(cores, ghz_override=None):
    """(GFLOP/s, description) from lscpu: cores x FMA units x fp32 lanes x 2 x GHz."""
    try:
        lscpu = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        lscpu = ""
    flags = set((re.search(r"^Flags:\s*(.*)$", lscpu, re.M) or [None, ""])[1].split())
    model = (re.search(r"^Model name:\s*(.*)$", lscpu, re.M) or [None, "?"])[1].strip()
    if "avx512f" in flags:
        units, lanes, isa = 2, 16, "AVX-512"
    elif "avx2" in flags and "fma" in flags:
        units, lanes, isa = 2, 8, "AVX2+FMA"
    else:
        units, lanes, isa = 1, 4, "SSE"
    if ghz_override:
        ghz, src = ghz_override, "--peak-ghz"
    else:
        ghz, src = None, None
        for key in ("CPU max MHz", "CPU MHz"):
            m = re.search(rf"^{key}:\s*([\d.]+)", lscpu, re.M)
            if m:
                ghz, src = float(m[1]) / 1e3, f"lscpu '{key}'"
                break
        if ghz is None:  # VMs often give lscpu no MHz line; the nominal clock is in /proc/cpuinfo.
            try:
                m = re.search(r"^cpu MHz\s*:\s*([\d.]+)", Path("/proc/cpuinfo").read_text(), re.M)
            except OSError:
                m = None
            ghz, src = (float(m[1]) / 1e3, "/proc/cpuinfo 'cpu MHz' (lscpu reports no MHz)") if m else (2.0, "guessed")
    peak = cores * units * lanes * 2 * ghz
    desc = (
        f"{model}: {cores} cores x {units} FMA units x {lanes} fp32 lanes ({isa}) x 2 flops x "
        f"{ghz:.2f} GHz ({src}) = {peak:.1f} GFLOP/s"
    )
    return peak, desc


def median_ms(fn, warmup, runs):
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(max(runs, 1)):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)


def alpha_bars(steps=25, beta_start=1e-4, ratio=1e4, max_beta=1.0 - 6e-8):
    """tmpd's exponential schedule (crates/tmpd-diffusion/src/schedule.rs)."""
    betas = [min(beta_start * math.exp(math.log(ratio) * i / (steps - 1)), max_beta) for i in range(steps)]
    out, acc = [], 1.0
    for b in betas:
        acc *= 1.0 - b
        out.append(acc)
    return torch.tensor(out, dtype=torch.float64)


def load_tmpd_weights(net, path):
    """Loads a tmpd model file (f32 safetensors) into `net`, strictly: same names and shapes."""
    import numpy as np

    raw = Path(path).read_bytes()
    n = int.from_bytes(raw[:8], "little")
    header = json.loads(raw[8 : 8 + n])
    state = {}
    for name, v in header.items():
        if name == "__metadata__":
            continue
        assert v["dtype"] == "F32", f"{name}: {v['dtype']}"
        a, b = v["data_offsets"]
        data = np.frombuffer(raw[8 + n + a : 8 + n + b], dtype=np.float32).reshape(v["shape"])
        state[name] = torch.from_numpy(data.copy())
    net.load_state_dict(state, strict=True)
    return len(state)


def time_torch(forward_runs, train_runs):
    torch.manual_seed(0)
    net = TemporalUnet()
    params = sum(p.numel() for p in net.parameters())
    assert params == OURS_PARAMS, f"PyTorch network has {params} parameters, tmpd's {OURS_PARAMS}"
    res = {"params": params, "threads": torch.get_num_threads()}

    net.eval()
    with torch.no_grad():
        for b in (50, 70):
            x = torch.randn(b, 64, 2)
            t = torch.arange(b) % 25
            res[f"forward_b{b}_ms"] = median_ms(lambda: net(x, t), 3, forward_runs)
    net.train()

    # The training step: what Trainer::train_step does.
    b, h = 128, 64
    data = torch.rand(256, h, 2) * 2 - 1
    ab = alpha_bars()
    sqrt_ab, sqrt_1mab = ab.sqrt().float(), (1 - ab).sqrt().float()
    # PyTorch's fastest CPU Adam (fused: ~35 ms for clip + step here, foreach ~120 ms, the default
    # per-tensor loop ~400 ms on this shared 2-core machine).
    try:
        opt = torch.optim.Adam(net.parameters(), lr=3e-4, fused=True)
    except (RuntimeError, TypeError, ValueError):
        opt = torch.optim.Adam(net.parameters(), lr=3e-4, foreach=True)
    params_list = list(net.parameters())
    ema = [p.detach().clone() for p in params_list]
    interior = torch.zeros(1, h, 1, dtype=torch.bool)
    interior[:, 1:-1] = True

    def train_step():
        idx = torch.randperm(data.shape[0])[:b]
        x0 = data[idx]
        t = torch.randint(0, len(ab), (b,))
        eps = torch.randn(b, h, 2)
        xt = sqrt_ab[t][:, None, None] * x0 + sqrt_1mab[t][:, None, None] * eps
        xt = torch.where(interior, xt, x0)  # start and goal given clean
        loss = (net(xt, t) - eps)[:, 1:-1].square().mean()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(params_list, 1.0)
        opt.step()
        with torch.no_grad():
            torch._foreach_lerp_(ema, [p.detach() for p in params_list], 1 - 0.995)
        return loss.item()

    res["train_b128_ms"] = median_ms(train_step, 2, train_runs)

    x = torch.randn(b, h, 2)
    t = torch.arange(b) % 25

    def fwd_bwd():
        net.zero_grad(set_to_none=True)
        net(x, t).square().mean().backward()

    res["fwd_bwd_b128_ms"] = median_ms(fwd_bwd, 2, train_runs)
    return net, res


def time_ours(forward_runs, train_runs, avx2=False):
    # One candle thread, as the tmpd binary sets it (candle's own pool spin-waits between ops).
    env = dict(os.environ, RAYON_NUM_THREADS=str(THREADS), CANDLE_NUM_THREADS=os.environ.get("CANDLE_NUM_THREADS", "1"))
    cmd = [
        "cargo", "run", "--release", "-q", "-p", "tmpd-diffusion", "--example", "network_timing", "--",
        "--forward-runs", str(forward_runs), "--train-runs", str(train_runs),
    ] + (["--avx2"] if avx2 else [])
    print("+ " + " ".join(cmd), file=sys.stderr, flush=True)
    out = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"network_timing failed ({out.returncode}):\n{out.stderr}")
    line = [l for l in out.stdout.splitlines() if l.startswith("{")][-1]
    return json.loads(line)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ours", action=argparse.BooleanOptionalAction, default=True,
                    help="also build and time tmpd's network (cargo example network_timing)")
    ap.add_argument("--json", metavar="OUT", help="write all numbers to this JSON file")
    ap.add_argument("--forward-runs", type=int, default=30)
    ap.add_argument("--train-runs", type=int, default=11)
    ap.add_argument("--weights", metavar="SAFETENSORS",
                    help="check that a tmpd model file (e.g. models/dense2d.safetensors) loads "
                         "into the PyTorch network with the same names and shapes, and exit")
    ap.add_argument("--omp-passive", action="store_true",
                    help="OMP_WAIT_POLICY=PASSIVE for PyTorch (fairer when the machine is not idle)")
    ap.add_argument("--avx2", action="store_true",
                    help="both sides on AVX2 vectors (PyTorch: ATEN_CPU_CAPABILITY, ONEDNN_MAX_CPU_ISA; tmpd: --avx2)")
    ap.add_argument("--rounds", type=int, default=1,
                    help="time both sides this many times, alternating which goes first; report medians")
    ap.add_argument("--peak-ghz", type=float, help="clock for the FP32 peak (default: from lscpu)")
    args = ap.parse_args()

    torch.set_num_threads(THREADS)
    busy = os.getloadavg()[0]
    if busy > 0.5:
        print(f"WARNING: load average {busy:.2f} before the run: the machine is not idle, so both "
              f"sides' timings are noisy (PyTorch's spinning OpenMP threads suffer most; see "
              f"--omp-passive)", file=sys.stderr)
    if args.weights:
        count = load_tmpd_weights(TemporalUnet(), args.weights)
        print(f"{args.weights}: all {count} tensors load into the PyTorch network (same names and shapes)")
        return
    peak, peak_desc = fp32_peak(THREADS, args.peak_ghz)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, eager, CPU "
          f"({torch.backends.cpu.get_cpu_capability()})", file=sys.stderr)
    print(f"FP32 peak assumption: {peak_desc}", file=sys.stderr)

    # Rounds alternate which side runs first (this shared machine's speed drifts by up to 3x
    # within minutes): the ratio of each round compares two timings minutes apart at most, and
    # the tables report medians over the rounds. A round's first `cargo run` also builds ours.
    rounds = []
    for r in range(max(args.rounds, 1)):
        if args.rounds > 1:
            print(f"round {r + 1} of {args.rounds}", file=sys.stderr, flush=True)
        ours = None
        if args.ours and r % 2 == 0:
            ours = time_ours(args.forward_runs, args.train_runs, args.avx2)
        net, theirs = time_torch(args.forward_runs, args.train_runs)
        if args.ours and r % 2 == 1:
            ours = time_ours(args.forward_runs, args.train_runs, args.avx2)
        if ours is not None and ours.get("params") != OURS_PARAMS:
            sys.exit(f"tmpd's network reports {ours.get('params')} parameters, expected {OURS_PARAMS}")
        rounds.append((ours, theirs))
    keys = ["forward_b50_ms", "forward_b70_ms", "train_b128_ms", "fwd_bwd_b128_ms"]
    if args.ours and all("direct_forward_b50_ms" in o for o, _ in rounds):
        # Our forward on the fast kernels, Winograd's F(4, 5) and the direct ones (which the
        # sampler does not use yet, see docs/reference.md), against the same PyTorch forward.
        for _, t in rounds:
            t["direct_forward_b50_ms"], t["direct_forward_b70_ms"] = t["forward_b50_ms"], t["forward_b70_ms"]
        keys += ["direct_forward_b50_ms", "direct_forward_b70_ms"]
    theirs = {k: statistics.median(t[k] for _, t in rounds) for k in keys}
    ours = None
    if args.ours:
        ours = {k: statistics.median(o[k] for o, _ in rounds) for k in keys}
        peaks = [o["fma_peak_gflops"] for o, _ in rounds if o.get("fma_peak_gflops")]
        if peaks:
            ours["fma_peak_gflops"], ours["fma_isa"] = max(peaks), rounds[0][0].get("fma_isa")
        ratios = {k: statistics.median(t[k] / o[k] for o, t in rounds) for k in keys}
    if ours is not None and ours.get("fma_peak_gflops") and not args.peak_ghz:
        # The nominal formula overstates CPUs that split 512-bit FMAs in two (AMD Zen 4): use
        # the peak measured by FMA chains on the same threads, next to the formula's figure.
        peak, peak_desc = ours["fma_peak_gflops"], (
            f"measured: {THREADS} threads of independent {ours.get('fma_isa', '?')} FMA chains, the "
            f"best of {len(rounds)} round(s) = {ours['fma_peak_gflops']:.1f} GFLOP/s (the nominal "
            f"formula: {peak_desc})")
        print(f"FP32 peak used: {peak_desc}", file=sys.stderr)

    cols = [
        ("forward B=50", "forward_b50_ms", forward_flops(net, 50)),
        ("forward B=70", "forward_b70_ms", forward_flops(net, 70)),
        ("train step B=128", "train_b128_ms", 3 * forward_flops(net, 128)),
        ("fwd + bwd B=128", "fwd_bwd_b128_ms", 3 * forward_flops(net, 128)),
    ]
    if "direct_forward_b50_ms" in keys:
        cols += [
            ("forward B=50, fast kernels", "direct_forward_b50_ms", forward_flops(net, 50)),
            ("forward B=70, fast kernels", "direct_forward_b70_ms", forward_flops(net, 70)),
        ]
    rows = [("GFLOP per call", [f"{f / 1e9:.2f}" for _, _, f in cols])]

    def add(name, res):
        rows.append((f"{name} ms", [f"{res[k]:.1f}" for _, k, _ in cols]))
        rows.append((f"{name} GFLOP/s", [f"{f / res[k] / 1e6:.1f}" for _, k, f in cols]))
        rows.append((f"{name} % of FP32 peak", [f"{100 * f / res[k] / 1e6 / peak:.1f}%" for _, k, f in cols]))

    add("PyTorch", theirs)
    if ours is not None:
        add("tmpd", ours)
        if len(rounds) > 1:
            for i, (o, t) in enumerate(rounds):
                rows.append((f"round {i + 1}: PyTorch / tmpd ms",
                             [f"{t[k]:.1f} / {o[k]:.1f} = {t[k] / o[k]:.2f}×" for _, k, _ in cols]))
        rows.append(("ratio PyTorch / tmpd (≥ 1.0: ours faster)" + (", median of the rounds' ratios" if len(rounds) > 1 else ""),
                     [f"{ratios[k]:.2f}×" for _, k, _ in cols]))

    print()
    print("| | " + " | ".join(c for c, _, _ in cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    for name, vals in rows:
        print(f"| {name} | " + " | ".join(vals) + " |")
    print()
    omp = os.environ.get("OMP_WAIT_POLICY", "default")
    print(f"2 threads each (PyTorch OMP_WAIT_POLICY: {omp}); medians of {args.forward_runs} forwards / {args.train_runs} training steps "
          f"after warm-up{f', then medians over {len(rounds)} rounds (alternating which side runs first)' if len(rounds) > 1 else ''}. train step = noising + forward + loss + backward + clip + Adam + EMA; "
          f"fwd + bwd = forward + backward only (tmpd's `network` bench). FLOPs: 2 x MACs of "
          f"conv/linear layers, training = 3 x forward, the same count for both sides (Winograd's F(4, 5) "
          f"does the 5-tap convolutions with 2.5x fewer multiply-adds, so tmpd's figures are the throughput "
          f"of the direct algorithm's work and can exceed the peak). Peak: {peak_desc}.")

    if args.json:
        out = {
            "torch_version": torch.__version__,
            "threads": THREADS,
            "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY"),
            "load_average_before": busy,
            "peak_gflops": peak,
            "peak_assumption": peak_desc,
            "flops": {k: f for _, k, f in cols},
            "pytorch": theirs,
            "tmpd": ours,
            "ratio_pytorch_over_tmpd": ratios if ours else None,
            "rounds": [{"pytorch": t, "tmpd": o} for o, t in rounds],
        }
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
