#!/usr/bin/env python3
"""Times onnxruntime-python on the face graphs and inputs `vfad bench face` hands it: the reference run.

    python3 benches/onnxruntime_face.py DIR ITERATIONS THREADS

DIR holds <graph>.onnx paths in graphs.txt ("name path input_name d0,d1,..." per line) and <name>.f32 input
tensors (raw little-endian float32). Prints one JSON object: per graph the median/best run time in ms and the
outputs' sum (so the caller can check both runtimes computed the same thing).
"""
import json
import sys
import time

import numpy as np
import onnxruntime as ort


def main(directory, iterations, threads):
    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    result = {"onnxruntime": ort.__version__}
    for line in open(f"{directory}/graphs.txt"):
        name, path, input_name, shape = line.split()
        shape = [int(d) for d in shape.split(",")]
        data = np.fromfile(f"{directory}/{name}.f32", dtype="<f4").reshape(shape)
        session = ort.InferenceSession(path, options, providers=["CPUExecutionProvider"])
        outputs = session.run(None, {input_name: data})
        times = []
        for _ in range(iterations):
            t0 = time.perf_counter()
            session.run(None, {input_name: data})
            times.append((time.perf_counter() - t0) * 1e3)
        times.sort()
        result[name] = {
            "median_ms": times[len(times) // 2],
            "best_ms": times[0],
            "output_sums": [float(np.asarray(o, dtype=np.float64).sum()) for o in outputs],
        }
    print(json.dumps(result))


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))
