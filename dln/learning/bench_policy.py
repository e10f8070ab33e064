"""scripts/bench policy: per-call latency of the exported policies (TorchScript, batch 1, CPU,
one thread), frozen (torch.jit.freeze) as the navigation node runs them.

Inputs are the real recorded samples of test/pytest/data/policy_samples.npz, cycled, so the
timing sees real values (people present or not). Prints, per method, METHOD_p50_ms and
METHOD_p99_ms over --calls calls after --warmup calls.

"One thread" covers BLAS too: Debian's torch hands matrix-vector products to OpenBLAS, whose
own thread pool would otherwise use every core (OPENBLAS_NUM_THREADS, default 1 here;
`OPENBLAS_NUM_THREADS=2 scripts/bench policy` shows the two-core figures).
"""
import argparse
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy/torch load OpenBLAS
import numpy as np  # noqa: E402

from dln import REPO  # noqa: E402
from dln.learning import policy as P  # noqa: E402

SAMPLES = os.path.join(REPO, "test", "pytest", "data", "policy_samples.npz")


def main(argv=None):
    p = argparse.ArgumentParser(prog="scripts/bench policy")
    p.add_argument("--models", default=os.path.join(REPO, "models"), help="folder holding proposed/, gc/, tc/")
    p.add_argument("--methods", default=",".join(P.METHODS))
    p.add_argument("--calls", type=int, default=2000)
    p.add_argument("--warmup", type=int, default=200)
    args = p.parse_args(argv)
    import torch
    torch.set_num_threads(1)
    torch.set_num_interop_threads(1)
    data = {k: v.astype(np.float32) for k, v in np.load(SAMPLES).items() if k != "feature_fingerprint"}
    n = len(data["ranges"])
    print(f"-- torch threads {torch.get_num_threads()}, OpenBLAS threads {os.environ['OPENBLAS_NUM_THREADS']}")
    for method in args.methods.split(","):
        try:
            module, card = P.load_policy(os.path.join(args.models, method), method=method, frozen=True)
        except P.ModelError as e:
            print(f"bench policy: error: {e}", file=sys.stderr)
            return 1
        calls = [P.input_tensors(method, {k: v[i:i + 1] for k, v in data.items()}) for i in range(n)]
        times = []
        with torch.no_grad():
            for i in range(args.warmup + args.calls):
                inputs = calls[i % n]
                t0 = time.perf_counter()
                module(*inputs)
                if i >= args.warmup:
                    times.append(time.perf_counter() - t0)
        ms = np.array(times) * 1e3
        print(f"-- {method}: {card['parameters']} parameters, {args.calls} calls, mean {ms.mean():.3f} ms, "
              f"max {ms.max():.3f} ms")
        print(f"{method}_p50_ms: {np.percentile(ms, 50):.3f}")
        print(f"{method}_p99_ms: {np.percentile(ms, 99):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
