#!/usr/bin/env python3
"""Times potpourri3d's heat-method solver (geometry-central) on icosphere_*.obj files, the reference
that `vfad bench bake` runs on the same meshes it bakes (it writes them and calls this script):

    VFAD_BENCH_PYTHON=path/to/python-with-potpourri3d vfad bench bake
    python3 geometry/benches/potpourri3d_heat.py DIR_WITH_ICOSPHERE_OBJS

Needs `pip install potpourri3d` (numpy comes with it). Prints factor time, one-source time, 468 sources,
and the mean relative error against the great-circle distance (vertices farther than 3h from the source).
"""
import sys
import time
from pathlib import Path

import numpy as np
import potpourri3d as pp3d


def read_obj(path):
    v, f = [], []
    for line in Path(path).read_text().splitlines():
        w = line.split()
        if not w:
            continue
        if w[0] == "v":
            v.append([float(x) for x in w[1:4]])
        elif w[0] == "f":
            f.append([int(x.split("/")[0]) - 1 for x in w[1:4]])
    return np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64)


def main(directory):
    for path in sorted(Path(directory).glob("icosphere_*.obj")):
        v, f = read_obj(path)
        n = len(v)
        t0 = time.perf_counter()
        # Default t_coef = 1.0 (t = h²); geometry-central does not use robust/intrinsic Delaunay here.
        solver = pp3d.MeshHeatMethodDistanceSolver(v, f)
        factor_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        d = solver.compute_distance(0)
        single_ms = (time.perf_counter() - t0) * 1e3
        p = v / np.linalg.norm(v, axis=1, keepdims=True)
        exact = np.arctan2(np.linalg.norm(np.cross(p[0], p), axis=1), p @ p[0])
        h = np.mean(np.linalg.norm(v[f[:, 0]] - v[f[:, 1]], axis=1))
        far = exact > 3 * h
        rel = np.abs(d[far] - exact[far]) / exact[far]
        sources = [k * n // 468 for k in range(468)]
        t0 = time.perf_counter()
        for s in sources:
            solver.compute_distance(s)
        bake_s = time.perf_counter() - t0
        print(
            f"potpourri3d {pp3d.__name__} icosphere {n} v: factor {factor_s:.3f} s, one source {single_ms:.2f} ms, "
            f"468 sources {bake_s:.3f} s = {bake_s * 1e3 / 468:.2f} ms/source; "
            f"error mean {100 * rel.mean():.3f} % max {100 * rel.max():.3f} %"
        )


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "/tmp/vfad-geodesic")
