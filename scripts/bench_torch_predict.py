#!/usr/bin/env python3
"""PyTorch baseline for `sarnet bench predict --vs-torch`: the 3D-GCN segmenter and SAR-Net
on the inputs the Rust benchmark wrote, timed the same way (median of --runs forward passes
after one warm-up, batch 1, torch.no_grad).

The segmenter is written from SARNET_SPEC.md's appendix and the project's own description
of the network (trainer/src/segmenter/): a surface convolution of 128 kernels, graph
convolutions 128→128, pool (rate 4, max over 4 neighbours), 128→256, 256→256, pool,
256→512, a global max, nearest-neighbour upsampling and the Conv1d head 1798→512→512→12.
Neighbourhoods are the k + 1 smallest of −2⟨a, b⟩ + ‖a‖² + ‖b‖² with the first dropped.
SAR-Net is scripts/bench_torch_reference.py's network.

Each network runs twice: as the reference computes it (the per-sample features copied to
every point before the head's first layer) and with that layer split as sarnet computes it
(`split`: same outputs, less arithmetic; for the segmenter also the upsampled levels
multiplied before their upsampling), so the ratios compare the frameworks on the
reference's arithmetic and on equal arithmetic.

    ~/.cache/sarnet-torch-venv/bin/python scripts/bench_torch_predict.py --inputs IN.safetensors
    ~/.cache/sarnet-torch-venv/bin/python scripts/bench_torch_predict.py \
        --check-fixture trainer/tests/fixtures/segmenter

`--check-fixture DIR` loads DIR/checkpoint.pth (the reference network's state dict) into
this segmenter and prints the largest difference from DIR/outputs_N.safetensors for each N,
given the fixture's pool indices: a check that this file computes the reference network.
"""

import argparse
import json
import os
import sys
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_torch_reference import SarNet  # noqa: E402

CATEGORIES = 6
NEIGHBOURS = 50
POOL_NEIGHBOURS = 4


def neighbours(v, k):
    """[B, V, k]: the k nearest other vertices (the k + 1 smallest distances, first dropped)."""
    inner = torch.bmm(v, v.transpose(1, 2))
    sq = (v * v).sum(2, keepdim=True)
    d = -2 * inner + sq + sq.transpose(1, 2)
    return torch.topk(d, k + 1, dim=2, largest=False)[1][:, :, 1:]


def nearest(target, source):
    """[B, Vt]: for each target vertex the nearest source vertex."""
    inner = torch.bmm(target, source.transpose(1, 2))
    d = (source * source).sum(2).unsqueeze(1) + (target * target).sum(2, keepdim=True) - 2 * inner
    return torch.topk(d, 1, dim=2, largest=False)[1][:, :, 0]


def gather(x, index):
    """x [B, V, C], index [B, M, k] → [B, M, k, C] (or [B, M] → [B, M, C])."""
    b = x.shape[0]
    base = torch.arange(b, device=x.device).view(b, *([1] * (index.dim() - 1))) * x.shape[1]
    return x.reshape(b * x.shape[1], -1)[(index + base).reshape(-1)].view(*index.shape, -1)


def unit_directions(v, index):
    """[B, V, k, 3]: unit vectors from each vertex to its neighbours."""
    return F.normalize(gather(v, index) - v.unsqueeze(2), dim=-1)


class SurfaceConv(nn.Module):
    def __init__(self, kernels):
        super().__init__()
        self.directions = nn.Parameter(torch.empty(3, kernels))

    def forward(self, index, v):
        theta = F.relu(unit_directions(v, index) @ F.normalize(self.directions, dim=0))
        return theta.max(2)[0]


class GraphConv(nn.Module):
    def __init__(self, d_in, d_out):
        super().__init__()
        self.out = d_out
        self.weights = nn.Parameter(torch.empty(d_in, 2 * d_out))
        self.bias = nn.Parameter(torch.empty(2 * d_out))
        self.directions = nn.Parameter(torch.empty(3, d_out))

    def forward(self, index, v, x):
        theta = F.relu(unit_directions(v, index) @ F.normalize(self.directions, dim=0))
        fused = x @ self.weights + self.bias
        centre, support = fused[:, :, : self.out], fused[:, :, self.out :]
        return centre + (theta * gather(support, index)).max(2)[0]


def pool(v, x, keep):
    """Max over each vertex's 4 neighbours, then the rows `keep` of vertices and features."""
    pooled = gather(x, neighbours(v, POOL_NEIGHBOURS)).max(2)[0]
    return v[:, keep], pooled[:, keep]


class Gcn3d(nn.Module):
    def __init__(self):
        super().__init__()
        self.conv_0 = SurfaceConv(128)
        self.conv_1 = GraphConv(128, 128)
        self.conv_2 = GraphConv(128, 256)
        self.conv_3 = GraphConv(256, 256)
        self.conv_4 = GraphConv(256, 512)
        self.conv1d_block = nn.Sequential(
            nn.Conv1d(1798, 512, 1), nn.ReLU(), nn.Conv1d(512, 512, 1), nn.ReLU(), nn.Conv1d(512, 12, 1)
        )
        for p in self.parameters():
            nn.init.uniform_(p, -0.05, 0.05)

    split = False

    def forward(self, v, category, keep1, keep2):
        b, n, _ = v.shape
        index = neighbours(v, NEIGHBOURS)
        fm0 = F.relu(self.conv_0(index, v))
        fm1 = F.relu(self.conv_1(index, v, fm0))
        v1, p1 = pool(v, fm1, keep1)
        index1 = neighbours(v1, NEIGHBOURS)
        fm2 = F.relu(self.conv_2(index1, v1, p1))
        fm3 = F.relu(self.conv_3(index1, v1, fm2))
        v2, p2 = pool(v1, fm3, keep2)
        fm4 = self.conv_4(neighbours(v2, NEIGHBOURS), v2, p2)
        glob = fm4.max(1)[0]
        up1, up2 = nearest(v, v1), nearest(v, v2)
        sample = torch.cat([glob, F.one_hot(category, CATEGORIES).float()], 1)
        if self.split:
            # As sarnet computes the head's first layer: in blocks of its weight columns, the
            # coarse levels multiplied before they are upsampled, the per-sample part once.
            first = self.conv1d_block[0]
            w = first.weight[:, :, 0]
            r1 = fm0.shape[2] + fm1.shape[2]
            r3 = r1 + fm2.shape[2] + fm3.shape[2]
            r4 = r3 + fm4.shape[2]
            fine = torch.cat([fm0, fm1], 2) @ w[:, :r1].T
            middle = gather(torch.cat([fm2, fm3], 2) @ w[:, r1:r3].T, up1)
            coarse = gather(fm4 @ w[:, r3:r4].T, up2)
            x = F.relu(fine + middle + coarse + F.linear(sample, w[:, r4:], first.bias).unsqueeze(1))
            return self.conv1d_block[2:](x.transpose(1, 2)).transpose(1, 2)
        point = torch.cat([fm0, fm1, gather(fm2, up1), gather(fm3, up1), gather(fm4, up2)], 2)
        feat = torch.cat([point, sample.unsqueeze(1).expand(-1, n, -1)], 2)
        return self.conv1d_block(feat.transpose(1, 2)).transpose(1, 2)


def median_ms(fn, runs):
    fn()
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append((time.perf_counter() - start) * 1000)
    times.sort()
    return times[len(times) // 2]


def bench(path, runs):
    from safetensors.torch import load_file

    torch.manual_seed(0)
    x = load_file(path)
    seg = Gcn3d().eval()
    sar = SarNet().eval()
    # Indices and the category come as f32 (exact below 2^24).
    pts, cat = x["seg_points"], x["category"].long()
    keep1, keep2 = x["pool_index_1"].long(), x["pool_index_2"].long()
    obs = x["sarnet_points"].transpose(1, 2)
    tpl = x["template"].T.unsqueeze(0)
    result = dict(implementation="pytorch", torch_version=torch.__version__, threads=torch.get_num_threads(),
                  segmenter_points=pts.shape[1], sarnet_points=obs.shape[2], runs=runs)
    with torch.no_grad():
        for split in (False, True):
            seg.split = split
            sar.encoder_decoder.split_heads = split
            suffix = "_split" if split else ""
            result["segmenter_ms" + suffix] = median_ms(lambda: seg(pts, cat, keep1, keep2), runs)
            result["sarnet_ms" + suffix] = median_ms(lambda: sar(obs, tpl, cat), runs)
    print(json.dumps(result))


def check_fixture(folder):
    from safetensors.torch import load_file

    net = Gcn3d()
    state = torch.load(f"{folder}/checkpoint.pth", map_location="cpu")
    state = {k.removeprefix("module."): v for k, v in state.get("net", state).items()}
    net.load_state_dict(state, strict=True)
    report = {}
    for name in sorted(os.listdir(folder)):
        if not name.startswith("inputs_"):
            continue
        n = name[len("inputs_") : -len(".safetensors")]
        x = load_file(f"{folder}/{name}")
        reference = load_file(f"{folder}/outputs_{n}.safetensors")["logits"]
        with torch.no_grad():
            for split in (False, True):
                net.split = split
                out = net(x["points"], x["category"], x["pool_index_1"], x["pool_index_2"])
                report[f"N={n}" + (" split" if split else "")] = float((out - reference).abs().max())
    print(json.dumps(report, indent=1))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--inputs", metavar="FILE")
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--check-fixture", metavar="DIR")
    args = parser.parse_args()
    if args.check_fixture:
        check_fixture(args.check_fixture)
    elif args.inputs:
        bench(args.inputs, args.runs)
    else:
        parser.error("give --inputs FILE or --check-fixture DIR")


if __name__ == "__main__":
    main()
