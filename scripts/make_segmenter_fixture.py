#!/usr/bin/env python3
"""Writes the 3D-GCN parity fixture of trainer/tests/segmenter_parity.rs.

Runs the public reference network (hetolin/SAR-Net, `net_respo/net_seg3d.py`, imported from
a local checkout given by --reference; none of its code is in this repository) with seed 0
and its own initialisation, on normalised point clouds, and records the rows its two pooling
layers drew so that sarnet can be fed the same ones.

    python3 -m venv ~/.cache/sarnet-torch-venv
    ~/.cache/sarnet-torch-venv/bin/pip install torch==2.15.0 numpy safetensors
    ~/.cache/sarnet-torch-venv/bin/python scripts/make_segmenter_fixture.py \
        --reference /path/to/SAR-Net --out trainer/tests/fixtures/segmenter

Writes checkpoint.pth ({"net": state_dict of nn.DataParallel(GCN3D(12, 6, 1, 50)), "epoch": 0}),
and per point count N: inputs_N.safetensors (points f32 [B, N, 3], category i64 [B],
pool_index_1 i64 [N/4], pool_index_2 i64 [N/16]) and outputs_N.safetensors (logits f32
[B, N, 12]).
"""
import argparse
import os
import sys

import numpy as np
import torch
from safetensors.numpy import save_file


def cloud(rng, n, kind):
    """A normalised cloud: points on a noisy surface, minus the centroid, over the max radius."""
    if kind == "cylinder":
        a = rng.uniform(0, 2 * np.pi, n)
        p = np.stack([0.3 * np.cos(a), rng.uniform(-0.5, 0.5, n), 0.3 * np.sin(a)], 1)
    elif kind == "sphere":
        v = rng.normal(size=(n, 3))
        p = v / np.linalg.norm(v, axis=1, keepdims=True) * 0.4
    else:  # a box-like view with a plane behind it
        half = n // 2
        obj = rng.uniform(-0.2, 0.2, (half, 3))
        plane = np.stack([rng.uniform(-0.6, 0.6, n - half), np.full(n - half, -0.25),
                          rng.uniform(-0.6, 0.6, n - half)], 1)
        p = np.concatenate([obj, plane])
    p = p + rng.normal(scale=0.005, size=p.shape)
    p = p - p.mean(0)
    return (p / np.linalg.norm(p, axis=1).max()).astype(np.float32)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reference", required=True, help="checkout of hetolin/SAR-Net")
    ap.add_argument("--out", required=True)
    ap.add_argument("--points", type=int, nargs="+", default=[2048, 816])
    args = ap.parse_args()
    sys.path.insert(0, os.path.abspath(args.reference))
    from net_respo.net_seg3d import GCN3D  # noqa: E402  (the reference network)

    torch.manual_seed(0)
    net = GCN3D(class_num=12, cat_num=6, support_num=1, neighbor_num=50).eval()
    assert sum(p.numel() for p in net.parameters()) == 1_687_564
    os.makedirs(args.out, exist_ok=True)
    torch.save({"net": torch.nn.DataParallel(net).state_dict(), "epoch": 0},
               os.path.join(args.out, "checkpoint.pth"))

    draws = []
    randperm = torch.randperm

    def recording_randperm(n, *a, **k):
        rows = randperm(n, *a, **k)
        draws.append(rows.clone())
        return rows

    torch.randperm = recording_randperm
    rng = np.random.default_rng(0)
    for n in args.points:
        kinds = ["cylinder", "scene", "sphere"]
        points = np.stack([cloud(rng, n, k) for k in kinds])
        category = np.array([0, 5, 1], dtype=np.int64)
        onehot = torch.nn.functional.one_hot(torch.from_numpy(category), 6).float()
        draws.clear()
        with torch.no_grad():
            logits = net(torch.from_numpy(points), onehot)
        assert len(draws) == 2
        n1 = n // 4
        save_file({
            "points": np.ascontiguousarray(points),
            "category": category,
            "pool_index_1": np.ascontiguousarray(draws[0][:n1].numpy().astype(np.int64)),
            "pool_index_2": np.ascontiguousarray(draws[1][:n1 // 4].numpy().astype(np.int64)),
        }, os.path.join(args.out, f"inputs_{n}.safetensors"))
        save_file({"logits": np.ascontiguousarray(logits.numpy())},
                  os.path.join(args.out, f"outputs_{n}.safetensors"))
        print(f"N={n}: logits {tuple(logits.shape)}, |logits| max {logits.abs().max():.4f}")


if __name__ == "__main__":
    main()
