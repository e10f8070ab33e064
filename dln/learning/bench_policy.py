"""scripts/bench policy: per-call latency of the exported policies (TorchScript, batch 1, CPU,
one thread), frozen (torch.jit.freeze) as the navigation node runs them, in each form:
accelerated (policy_accelerated.pt, the project's int8/float16 kernels), stock
(policy.pt, float32, plain torch) and stock-onednn (the stock file after
torch.jit.optimize_for_inference, which hands convolutions to oneDNN where torch has it).

Inputs are the real recorded samples of test/pytest/data/policy_samples.npz, cycled, so the
timing sees real values (people present or not). Prints, per method and form,
METHOD_FORM_p50_ms and METHOD_FORM_p99_ms over --calls calls after --warmup calls (the forms
alternate in blocks of 100 calls, so a slow minute of this machine hits them alike).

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
    p.add_argument("--forms", default="accelerated,stock,stock-onednn")
    p.add_argument("--calls", type=int, default=2000)
    p.add_argument("--warmup", type=int, default=200)
    args = p.parse_args(argv)
    import torch
    torch.set_num_threads(1)
    torch.set_num_interop_threads(1)
    data = {k: v.astype(np.float32) for k, v in np.load(SAMPLES).items() if k != "feature_fingerprint"}
    n = len(data["ranges"])
    forms = [f for f in args.forms.split(",") if f]
    print(f"-- torch {torch.__version__}, threads {torch.get_num_threads()}, OpenBLAS threads "
          f"{os.environ['OPENBLAS_NUM_THREADS']}, oneDNN {'yes' if torch.backends.mkldnn.is_available() else 'no'}")
    for method in args.methods.split(","):
        modules = {}
        for form in forms:
            try:
                module, card = P.load_policy(os.path.join(args.models, method), method=method, frozen=True,
                                             form="stock" if form.startswith("stock") else form)
            except P.ModelError as e:
                print(f"bench policy: error: {e}", file=sys.stderr)
                return 1
            if form == "stock-onednn":
                module = torch.jit.optimize_for_inference(module)
            modules[form] = module
        calls = [P.input_tensors(method, {k: v[i:i + 1] for k, v in data.items()}) for i in range(n)]
        times = {form: [] for form in forms}
        with torch.no_grad():
            for block in range((args.warmup + args.calls) // 100):
                for form, module in modules.items():
                    for i in range(block * 100, block * 100 + 100):
                        inputs = calls[i % n]
                        t0 = time.perf_counter()
                        module(*inputs)
                        if i >= args.warmup:
                            times[form].append(time.perf_counter() - t0)
        for form in forms:
            ms = np.array(times[form]) * 1e3
            key = f"{method}_{form.replace('-', '_')}"
            print(f"-- {method} {form}: {card['parameters']} parameters, {len(ms)} calls, mean {ms.mean():.3f} ms, "
                  f"max {ms.max():.3f} ms")
            print(f"{key}_p50_ms: {np.percentile(ms, 50):.3f}")
            print(f"{key}_p99_ms: {np.percentile(ms, 99):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
