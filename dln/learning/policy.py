"""Exported policies: TorchScript file + model card, and loading them safely.

A policy folder (models/proposed, models/gc, models/tc) holds ``policy.pt`` (TorchScript)
and ``card.json`` (the model card). ``load_policy`` refuses, with one line naming the file
and the field, a folder whose card is missing or malformed, whose TorchScript file does not
match the card's SHA-256, or whose feature spec differs from ``dln.learning.features``'s: a model
trained on other inputs would silently misbehave.

Inputs per method (names of ``dln.learning.features`` outputs, in call order):
  proposed: ranges, plan, odom, people, people_mask -> (cmd, local_plan, a, b)
  gc:       ranges, subgoal                         -> (cmd, empty)
  tc:       ranges, plan                            -> (cmd, empty)
"""
import hashlib
import json
import os
import subprocess
from typing import Dict, Optional

import numpy as np

from dln.learning import features as F

CARD_VERSION = 1
# the deployed model (int8 and float16 weights, dln/learning/deploy.py) may differ from the trained
# float32 one by this much, in the outputs' units (m/s, rad/s, m, attention weights); above
# it the export fails
DEPLOYED_TOLERANCE = 0.02
BATCH1_PARITY_SAMPLES = 64   # export also checks this many samples one call each (batch 1)
POLICY_FILE = "policy.pt"
CARD_FILE = "card.json"
METHODS = ("proposed", "gc", "tc")
INPUTS = {
    "proposed": ("ranges", "plan", "odom", "people", "people_mask"),
    "gc": ("ranges", "subgoal"),
    "tc": ("ranges", "plan"),
}
OUTPUTS = {
    "proposed": ("cmd", "local_plan", "attention_a", "attention_b"),
    "gc": ("cmd", "attention"),
    "tc": ("cmd", "attention"),
}
INPUT_DOC = {
    "ranges": ("[beams]", "m", "features.lidar_input: REP 117 values cleaned, clipped to [0, lidar_clip]"),
    "subgoal": ("[3]", "rad, m, rad", "features.subgoal_input: angle, min(distance, subgoal_clip), relative yaw"),
    "plan": ("[plan_points, 2]", "m", "features.plan_input: G in the robot frame"),
    "odom": ("[2]", "m/s, rad/s", "features.odom_input"),
    "people": ("[max_people, 2 history_steps]", "m", "features.PeopleHistory.features: rows nearest first"),
    "people_mask": ("[max_people]", "1", "1 = a real person in that row"),
}
OUTPUT_DOC = {
    "cmd": ("[2]", "m/s, rad/s", "(v, w), not clamped (the node clamps to 0.6 m/s, 1.2 rad/s)"),
    "local_plan": ("[future_steps, 4]", "m, m, 1, 1", "L: (x, y, cos, sin) at t+1..t+5 s, robot frame at t"),
    "attention_a": ("[4]", "1", "local planner attention over (f_g, f_r, f_h, f_o), sums to 1"),
    "attention_b": ("[3]", "1", "velocity controller attention over (f_l, f_r, f_g), sums to 1"),
    "attention": ("[0]", "", "the baselines fuse by concatenation: no attention"),
}
NORMALISATION = {
    "ranges": "/ lidar_clip (10 m)",
    "plan, people, L (x, y)": "/ 5 m",
    "odom, cmd": "v / 0.6 m/s, w / 1.2 rad/s",
    "subgoal": "angle / pi, distance / subgoal_clip, yaw / pi",
    "where": "inside the exported model (buffers): callers pass physical units",
}


class ModelError(Exception):
    """A policy folder that cannot be used; the message is one line naming the file."""


def file_sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def git_commit(repo: str) -> str:
    try:
        out = subprocess.run(["git", "-C", repo, "rev-parse", "--short=12", "HEAD"], capture_output=True,
                             text=True, timeout=10)
        dirty = subprocess.run(["git", "-C", repo, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
        commit = out.stdout.strip() or "unknown"
        return commit + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def build_eager(method: str, spec: F.FeatureSpec = None):
    """A fresh (untrained) eager model of `method`."""
    from dln.learning import nets
    spec = spec or F.FeatureSpec()
    if method == "gc":
        return nets.GoalController(spec)
    if method == "tc":
        return nets.TrajectoryController(spec)
    if method == "proposed":
        return nets.ProposedPolicy(nets.LocalPlanner(spec), nets.VelocityController(spec))
    raise ModelError(f"unknown method {method!r} (expected one of {', '.join(METHODS)})")


def input_tensors(method: str, arrays: Dict[str, np.ndarray]):
    """The call arguments of `method` from a dict of float arrays with a batch axis."""
    import torch
    return tuple(torch.as_tensor(np.asarray(arrays[name], dtype=np.float32)) for name in INPUTS[method])


def max_abs_diff(a, b) -> float:
    worst = 0.0
    for x, y in zip(a, b):
        if x.numel():
            worst = max(worst, float((x - y).abs().max()))
    return worst


def _require_ops():
    """Loads the policy kernels (torch.ops.dln) or raises ModelError naming the library."""
    from dln.learning import deploy
    try:
        deploy.load_ops()
    except deploy.OpsError as e:
        raise ModelError(str(e))


def export(model, method: str, out_dir: str, samples: Dict[str, np.ndarray], card_extra: dict,
           spec: F.FeatureSpec = None, repo: Optional[str] = None) -> dict:
    """Deploys a trained `model` (dln/learning/deploy.py: int8/float16 weights, fused kernels), scripts
    it, saves policy.pt + card.json in out_dir, returns the card. Two figures go into the
    card: the parity of the eager and TorchScript deployed model on `samples` (above 1e-5
    the export fails) and the deployed model's largest difference from the trained float32
    one (above DEPLOYED_TOLERANCE the export fails)."""
    import torch
    from dln.learning import deploy, nets
    spec = spec or F.FeatureSpec()
    trained = model.eval()
    _require_ops()
    model = deploy.deployable(trained)
    os.makedirs(out_dir, exist_ok=True)
    scripted = torch.jit.script(model)
    path = os.path.join(out_dir, POLICY_FILE)
    tmp = path + ".partial"
    scripted.save(tmp)
    loaded = torch.jit.load(tmp)
    args = input_tensors(method, samples)
    with torch.no_grad():
        batched = model(*args)
        parity = max_abs_diff(batched, loaded(*args))
        # the robot calls with batch 1, which takes other code paths (nets.Linear's GEMV,
        # PointNet on the real rows only): one call per sample must give the batch's rows
        for i in range(min(BATCH1_PARITY_SAMPLES, args[0].shape[0])):
            one = loaded(*(a[i:i + 1] for a in args))
            parity = max(parity, max_abs_diff([b[i:i + 1] for b in batched], one))
        deployed_diff = max_abs_diff(trained(*args), batched)
    if not parity <= 1e-5:
        os.remove(tmp)
        raise ModelError(f"{path}: TorchScript differs from the eager model by {parity:g} (> 1e-5)")
    if not deployed_diff <= DEPLOYED_TOLERANCE:
        os.remove(tmp)
        raise ModelError(f"{path}: the deployed weights change the outputs by {deployed_diff:g} "
                         f"(> {DEPLOYED_TOLERANCE})")
    os.replace(tmp, path)
    card = {
        "card_version": CARD_VERSION,
        "method": method,
        "file": POLICY_FILE,
        "file_sha256": file_sha256(path),
        "file_bytes": os.path.getsize(path),
        "parameters": nets.parameter_count(trained),
        "deploy_format": deploy.DEPLOY_FORMAT,
        "deployed_max_abs_diff": deployed_diff,
        "inputs": [{"name": n, "shape": INPUT_DOC[n][0], "units": INPUT_DOC[n][1], "source": INPUT_DOC[n][2]}
                   for n in INPUTS[method]],
        "outputs": [{"name": n, "shape": OUTPUT_DOC[n][0], "units": OUTPUT_DOC[n][1], "meaning": OUTPUT_DOC[n][2]}
                    for n in OUTPUTS[method]],
        "normalisation": NORMALISATION,
        "feature_spec": spec.to_dict(),
        "feature_fingerprint": spec.fingerprint(),
        "parity_max_abs_diff": parity,
        "parity_samples": int(args[0].shape[0]),
        "parity_batch1_samples": int(min(BATCH1_PARITY_SAMPLES, args[0].shape[0])),
        "torch_version": torch.__version__,
        "commit": git_commit(repo) if repo else "unknown",
    }
    card.update(card_extra)
    with open(os.path.join(out_dir, CARD_FILE + ".partial"), "w") as f:
        json.dump(card, f, indent=2, sort_keys=True)
        f.write("\n")
    os.replace(os.path.join(out_dir, CARD_FILE + ".partial"), os.path.join(out_dir, CARD_FILE))
    return card


def read_card(model_dir: str) -> dict:
    card_path = os.path.join(model_dir, CARD_FILE)
    if not os.path.isdir(model_dir):
        raise ModelError(f"{model_dir}: no such model folder")
    if not os.path.exists(card_path):
        raise ModelError(f"{card_path}: model card missing")
    try:
        with open(card_path) as f:
            card = json.load(f)
    except (OSError, ValueError) as e:
        raise ModelError(f"{card_path}: unreadable model card ({e})")
    for key in ("card_version", "method", "file", "file_sha256", "feature_spec", "feature_fingerprint"):
        if key not in card:
            raise ModelError(f"{card_path}: field '{key}' missing")
    if card["card_version"] != CARD_VERSION:
        raise ModelError(f"{card_path}: card_version {card['card_version']}, this code reads {CARD_VERSION}")
    if card["method"] not in METHODS:
        raise ModelError(f"{card_path}: method {card['method']!r} is not one of {', '.join(METHODS)}")
    return card


def check_spec(card: dict, card_path: str, spec: F.FeatureSpec):
    """Refuses a card whose inputs differ from the feature module's (names the fields)."""
    try:
        theirs = F.FeatureSpec.from_dict(card["feature_spec"])
    except (TypeError, ValueError, KeyError) as e:
        raise ModelError(f"{card_path}: field 'feature_spec' does not describe a FeatureSpec ({e})")
    if theirs.fingerprint() != spec.fingerprint() or card["feature_fingerprint"] != spec.fingerprint():
        ours = spec.to_dict()
        diff = [f"{k}: model {v} vs features {ours.get(k)}" for k, v in theirs.to_dict().items() if ours.get(k) != v]
        detail = "; ".join(diff) if diff else f"fingerprint {card['feature_fingerprint']}"
        raise ModelError(f"{card_path}: model inputs do not match dln/learning/features.py "
                         f"({spec.fingerprint()}): {detail}")


def load_policy(model_dir: str, spec: F.FeatureSpec = None, method: Optional[str] = None, frozen: bool = False):
    """(TorchScript module in eval mode, card) of a policy folder, or ModelError. frozen:
    torch.jit.freeze (weights inlined as constants), outputs within 1e-5 of the file's
    (tested)."""
    import torch
    spec = spec or F.FeatureSpec()
    card = read_card(model_dir)
    card_path = os.path.join(model_dir, CARD_FILE)
    if method is not None and card["method"] != method:
        raise ModelError(f"{card_path}: holds method {card['method']!r}, not {method!r}")
    check_spec(card, card_path, spec)
    path = os.path.join(model_dir, card["file"])
    if not os.path.exists(path):
        raise ModelError(f"{path}: TorchScript file missing (named by {card_path})")
    if file_sha256(path) != card["file_sha256"]:
        raise ModelError(f"{path}: SHA-256 differs from its card's file_sha256 (file replaced or damaged)")
    _require_ops()   # the deployed models call torch.ops.dln.*
    try:
        module = torch.jit.load(path, map_location="cpu")
    except (RuntimeError, ValueError) as e:
        raise ModelError(f"{path}: not a loadable TorchScript file ({str(e).splitlines()[0]})")
    module.eval()
    if frozen:
        module = torch.jit.freeze(module)
    return module, card


def eager_from_scripted(scripted, method: str, spec: F.FeatureSpec = None):
    """An eager model with the weights of a TorchScript policy (for parity checks): the
    deployed form (dln/learning/deploy.py) for a deployed file, dln.learning.nets for a float32 one."""
    from dln.learning import deploy
    model = build_eager(method, spec)
    if deploy.is_deployed(scripted):
        model = deploy.deployable(model)
    model.load_state_dict(scripted.state_dict())
    return model.eval()
