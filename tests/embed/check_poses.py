#!/usr/bin/python3
"""Reads pose lines (osteon's JSONL pose format) with nothing of osteon: every line has every
bone of the built-in model, unit quaternions, seq counting from 0; the skeleton is rigid (each
bone's centre, seen from its parent's frame, stays where it is in every line, to 1e-9 of the
skeleton's size) and it moves (some bone turns by more than 10 degrees over the run).
usage: check_poses.py FRAMES.json POSES.jsonl:LINES [...]"""
import json
import math
import sys


def qmul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)


def rotate_inv(q, v):  # conj(q) * v * q
    w, x, y, z = q
    r = qmul(qmul((w, -x, -y, -z), (0.0, *v)), q)
    return r[1:]


def check(frames, path, want):
    parent = {b["name"]: b["parent"] for b in frames["bones"]}
    lines = [json.loads(l) for l in open(path) if l.strip()]
    assert len(lines) == want, f"{path}: {len(lines)} lines, expected {want}"
    ref = None
    first_rot = {}
    max_turn = 0.0
    max_dev = 0.0
    for k, line in enumerate(lines):
        assert line["seq"] == k, f"{path}:{k + 1}: seq {line['seq']}"
        bones = {b["name"]: b for b in line["bones"]}
        assert set(bones) == set(parent), f"{path}:{k + 1}: bones {sorted(bones)}"
        rel = {}
        for name, b in bones.items():
            q = b["rotation"]
            n = math.sqrt(sum(c * c for c in q))
            assert abs(n - 1.0) < 1e-12, f"{path}:{k + 1}: {name}: |q| = {n}"
            p = parent[name]
            if p is not None:
                d = [b["position"][i] - bones[p]["position"][i] for i in range(3)]
                rel[name] = rotate_inv(bones[p]["rotation"], d)
            if name not in first_rot:
                first_rot[name] = q
            dot = abs(sum(a * c for a, c in zip(first_rot[name], q)))
            max_turn = max(max_turn, 2 * math.degrees(math.acos(min(1.0, dot))))
        if ref is None:
            ref = rel
        for name, v in rel.items():
            max_dev = max(max_dev, max(abs(v[i] - ref[name][i]) for i in range(3)))
    assert max_dev < 1e-9, f"{path}: not rigid: a child's centre moved by {max_dev} in its parent's frame"
    assert max_turn > 10.0, f"{path}: the skeleton does not move (largest turn {max_turn:.3f} degrees)"
    print(f"{path}: {len(lines)} lines, {len(parent)} bones, rigid to {max_dev:.2e}, largest turn {max_turn:.1f} deg")


def main():
    frames = json.load(open(sys.argv[1]))
    for arg in sys.argv[2:]:
        path, want = arg.rsplit(":", 1)
        check(frames, path, int(want))


if __name__ == "__main__":
    main()
