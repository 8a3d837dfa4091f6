#!/usr/bin/env python3
"""PyTorch baseline for `sarnet bench train`: SAR-Net written from SARNET_SPEC.md §3 (shared/design/).

The network is written channels-first with Conv1d / InstanceNorm1d layers and the head
inputs concatenated per point, as the spec describes the reference network. It prints one
JSON object with the same keys as `sarnet bench train`:

    train_samples_per_second   forward + backward + Adam step, batch 32, N = 1024
    infer_ms_per_instance      test-mode forward, batch 1, N = 1024

Setup (a venv outside the repository; PyPI's default torch wheel works on CPU):

    python3 -m venv ~/.cache/sarnet-torch-venv
    ~/.cache/sarnet-torch-venv/bin/pip install torch==2.15.0 numpy safetensors

Run on the machine being compared, e.g. the 2-core CI machine:

    ~/.cache/sarnet-torch-venv/bin/python scripts/bench_torch_reference.py
    ~/.cache/sarnet-torch-venv/bin/python scripts/bench_torch_reference.py --device cuda

`--split-heads` computes each head's first layer as sarnet does: the weight columns that see
the per-sample global features are applied once per sample and broadcast, instead of to a
copy of those features at every point (same outputs, about 3.7 times fewer operations), to
compare the frameworks on the same arithmetic.

`--check-fixture DIR` instead loads DIR/checkpoint.pth into this network and prints the
largest differences from DIR/outputs.safetensors (a check that this file matches the
reference network the fixture came from).
"""

import argparse
import json
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

CATEGORIES = 6


class PointEncoder(nn.Module):
    """3→64→64→128→256→512 Conv1d + InstanceNorm1d + ReLU; max-pool of layers 3–5 (896)."""

    def __init__(self):
        super().__init__()
        sizes = [3, 64, 64, 128, 256, 512]
        for i in range(5):
            setattr(self, f"e_conv{i + 1}", nn.Conv1d(sizes[i], sizes[i + 1], 1))
        self.norms = nn.ModuleList(nn.InstanceNorm1d(s) for s in sizes[1:])

    def forward(self, x):  # x: [B, 3, N]
        pooled = []
        for i in range(5):
            x = F.relu(self.norms[i](getattr(self, f"e_conv{i + 1}")(x)))
            if i >= 2:
                pooled.append(torch.max(x, 2)[0])
        return torch.cat(pooled, 1)  # [B, 896]


def conv_mlp(sizes, last_linear=True):
    layers = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Conv1d(sizes[i], sizes[i + 1], 1))
        if not (last_linear and i == len(sizes) - 2):
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


def split_first_layer(mlp, point, glob):
    """`mlp(cat([point, glob.expand(...)], 1))` with the first Conv1d split: relu(W_p·x + (W_g·g + b))."""
    first = mlp[0]
    k = point.shape[1]
    w = first.weight[:, :, 0]  # [out, in]
    per_sample = F.linear(glob[:, :, 0], w[:, k:], first.bias)  # [B, out]
    x = F.relu(F.conv1d(point, w[:, :k, None]) + per_sample[:, :, None])
    return mlp[2:](x)  # mlp[1] is the first ReLU


def fc_mlp(sizes):
    layers = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


def select(x, cat):
    """[B, 18, M] → the 3 channels 3c..3c+2 of each sample's category: [B, 3, M]."""
    b, _, m = x.shape
    x = x.view(b * CATEGORIES, 3, m)
    index = torch.arange(b, device=x.device) * CATEGORIES + cat
    return x[index]


class EncoderDecoder(nn.Module):
    def __init__(self):
        super().__init__()
        self.posefeat = PointEncoder()
        self.transfeat = PointEncoder()
        self.category_local = conv_mlp([3, 64, 64, 64], last_linear=False)
        self.category_global = conv_mlp([64, 128, 1024], last_linear=False)
        self.deformation = conv_mlp([3 + 64 + 1024 + 896, 512, 256, 128, 64, 18])
        self.sym = conv_mlp([3 + 1024 + 896, 512, 256, 128, 64, 18])
        self.vote = conv_mlp([3 + 1024 + 896, 512, 256, 128, 64, 18])
        self.reg_size = fc_mlp([896, 512, 256, 64, 18])

    split_heads = False

    def head(self, mlp, point, glob):
        if self.split_heads:
            return split_first_layer(mlp, point, glob)
        return mlp(torch.cat([point, glob.expand(-1, -1, point.shape[2])], 1))

    def forward(self, points, template, cat, gt_sym=None):
        """points [B, 3, N], template [B, 3, 36], cat [B]; gt_sym [B, 3, N] = teacher forcing."""
        n = points.shape[2]
        f_p = self.posefeat(points)
        local = self.category_local(template)
        t_global = torch.mean(self.category_global(local), 2)
        glob = torch.cat([t_global, f_p], 1).unsqueeze(2)
        pred_sa = template + select(self.head(self.deformation, torch.cat([template, local], 1), glob), cat)
        pred_sc = select(self.head(self.sym, points, glob), cat)
        coarse_raw = torch.cat([points, pred_sc if gt_sym is None else gt_sym], 2)
        coarse = coarse_raw - coarse_raw.mean(2, keepdim=True)
        f_g = self.transfeat(coarse)
        vote_glob = torch.cat([t_global, f_g], 1).unsqueeze(2)
        pred_oc = select(self.head(self.vote, coarse, vote_glob), cat) + coarse_raw
        size = self.reg_size(f_g).view(-1, CATEGORIES, 3)
        pred_os = size[torch.arange(size.shape[0], device=size.device), cat]
        return pred_sa, pred_sc, pred_oc, pred_os


class SarNet(nn.Module):
    def __init__(self):
        super().__init__()
        self.encoder_decoder = EncoderDecoder()
        for m in self.modules():
            if isinstance(m, (nn.Conv1d, nn.Linear)):
                nn.init.normal_(m.weight, 0.0, 0.02)

    def forward(self, *args, **kwargs):
        return self.encoder_decoder(*args, **kwargs)


def losses(out, sa_targets, sc, oc, os_):
    """Spec §3.5. sa_targets [B, 12, 3, 36], sc [B, 3, N], oc [B, 3, 1], os_ [B, 3]."""
    pred_sa, pred_sc, pred_oc, pred_os = out
    l_sa = (pred_sa.unsqueeze(1) - sa_targets).abs().mean((2, 3)).min(1)[0].mean()
    l_sc = (pred_sc - sc).abs().mean()
    l_oc = sum((pred_oc[:, a] - oc[:, a]).abs().mean() for a in range(3))
    l_os = sum((pred_os[:, a] - os_[:, a]).abs().mean() for a in range(3))
    return l_sa + l_sc + l_oc + l_os, l_sa, l_sc, l_oc, l_os


def synthetic_batch(batch, n, device, generator):
    def rand(*shape):
        return torch.rand(*shape, generator=generator).mul(2).sub(1).to(device)

    return dict(
        points=rand(batch, 3, n),
        template=rand(batch, 3, 36),
        cat=torch.arange(batch, device=device) % CATEGORIES,
        sa=rand(batch, 12, 3, 36),
        sc=rand(batch, 3, n),
        oc=rand(batch, 3, 1),
        os=rand(batch, 3).abs(),
    )


def sync(device):
    if device.type == "cuda":
        torch.cuda.synchronize()


def bench(device, batch, n, warmup, steps, infer_runs, split_heads=False):
    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(0)
    net = SarNet().to(device)
    net.encoder_decoder.split_heads = split_heads
    opt = torch.optim.Adam(net.parameters(), lr=1e-4 * batch / 8, betas=(0.9, 0.999))
    data = synthetic_batch(batch, n, device, gen)
    net.train()

    def step():
        out = net(data["points"], data["template"], data["cat"], gt_sym=data["sc"])
        total = losses(out, data["sa"], data["sc"], data["oc"], data["os"])[0]
        opt.zero_grad()
        total.backward()
        opt.step()

    for _ in range(warmup):
        step()
    sync(device)
    start = time.perf_counter()
    for _ in range(steps):
        step()
    sync(device)
    train_sps = steps * batch / (time.perf_counter() - start)

    one = synthetic_batch(1, n, device, gen)
    net.eval()
    with torch.no_grad():
        for _ in range(2):
            net(one["points"], one["template"], one["cat"])
        sync(device)
        start = time.perf_counter()
        for _ in range(infer_runs):
            net(one["points"], one["template"], one["cat"])
        sync(device)
        infer_ms = (time.perf_counter() - start) * 1000 / infer_runs
    return dict(
        implementation="pytorch",
        split_heads=split_heads,
        torch_version=torch.__version__,
        device=str(device),
        threads=torch.get_num_threads(),
        batch=batch,
        points=n,
        train_steps=steps,
        train_samples_per_second=train_sps,
        infer_ms_per_instance=infer_ms,
    )


def check_fixture(folder, split_heads=False):
    from safetensors.torch import load_file

    net = SarNet()
    net.encoder_decoder.split_heads = split_heads
    state = torch.load(f"{folder}/checkpoint.pth", map_location="cpu")
    net.load_state_dict(state.get("net", state), strict=True)
    inputs = load_file(f"{folder}/inputs.safetensors")
    outputs = load_file(f"{folder}/outputs.safetensors")
    pts = inputs["points"].transpose(1, 2)
    tpl = inputs["template"].transpose(1, 2)
    cat = inputs["category"]
    with torch.no_grad():
        ours = net(pts, tpl, cat)
        report = {}
        for name, value in zip(["pred_sa", "pred_sc", "pred_oc", "pred_os"], ours):
            reference = outputs[name]
            if value.dim() == 3:
                # The fixture's header says [B, M, 3]; its bytes are the [B, 3, M] buffer.
                report[name] = {
                    "points_major": float((value.transpose(1, 2) - reference).abs().max()),
                    "channels_first_bytes": float((value.reshape(reference.shape) - reference).abs().max()),
                }
            else:
                report[name] = float((value - reference).abs().max())
        sc = inputs["sym_points"].transpose(1, 2)
        out = net(pts, tpl, cat, gt_sym=sc)
        loss = losses(
            out,
            inputs["sa_targets"].transpose(2, 3),
            sc,
            inputs["center"].unsqueeze(2),
            inputs["size"],
        )
        report["loss"] = [float(v) for v in loss]
        report["reference_loss"] = outputs["loss"].tolist()
    print(json.dumps(report, indent=1))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--points", type=int, default=1024)
    parser.add_argument("--warmup", type=int, default=1)
    parser.add_argument("--steps", type=int, default=3)
    parser.add_argument("--infer-runs", type=int, default=10)
    parser.add_argument("--split-heads", action="store_true")
    parser.add_argument("--check-fixture", metavar="DIR")
    args = parser.parse_args()
    if args.check_fixture:
        check_fixture(args.check_fixture, args.split_heads)
        return
    result = bench(
        torch.device(args.device), args.batch, args.points, args.warmup, args.steps, args.infer_runs, args.split_heads
    )
    print(json.dumps(result))


if __name__ == "__main__":
    main()
