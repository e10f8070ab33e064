"""scripts/train: the paper's three Adam stages (III-D) plus the TC baseline, resumable.

  stage 1  gc  Goal Controller on the expert's (v, w); gives the lidar ResNet
  stage 2  lp  local planner on the expert's future poses (samples with future_ok only),
               lidar ResNet loaded from stage 1 and frozen ("optimize for the rest of this
               component")
  stage 3  vc  velocity controller on the expert's (v, w) with the local planner loaded
               (frozen: its f_r, f_g and predicted L are the controller's inputs)
           tc  Trajectory Controller baseline (lidar + G), trained from scratch like GC

Several --dataset files are concatenated (DAgger: the demonstrations plus each iteration's
labelled bags); --init DIR starts every stage from another run's best weights instead of
scratch (fine-tuning; stage 2's frozen lidar ResNet is still this run's stage 1).

L2 loss in network units (dln/learning/nets.py), batch 300, Adam. Validation split by episode
(never by sample), seeded; the best epoch by validation loss is kept. Each stage writes
OUT/STAGE/checkpoint.pt after every epoch (model, optimiser, history, best weights), so a
rerun continues where it stopped and skips finished stages; OUT/train.log gets the
configuration, git commit and every dataset's SHA-256, then one line per epoch;
OUT/curves.png is redrawn after every epoch. At the end the three policies are exported
(TorchScript + model card, dln/learning/policy.py) to --export (default OUT/models).

Stage 2 sets the odometry input to (0, 0) for half of its training samples by default
(--odom-dropout 0.5, not in the paper): without it the planner learns to copy the robot's
current motion, and a robot that stalls against an obstacle predicts staying put.

Frozen parts are run once over the dataset and cached in memory (stage 2: the lidar ResNet
map; stage 3: the local planner's f_r, f_g and L), which makes stages 2 and 3 cheap.
"""
import argparse
import json
import math
import os
import sys
import time

import numpy as np

from dln import REPO
from dln.learning import features as F
from dln.learning import policy as P

STAGES = ("gc", "lp", "vc", "tc")
STAGE_TITLE = {"gc": "stage 1: Goal Controller", "lp": "stage 2: local planner",
               "vc": "stage 3: velocity controller", "tc": "Trajectory Controller"}
DEFAULT_EPOCHS = {"gc": 8, "lp": 6, "vc": 15, "tc": 8}
DEFAULT_SAMPLES = {"gc": 30000, "lp": 0, "vc": 0, "tc": 30000}  # per epoch; 0 = every training sample
DEFAULT_DATASET = os.path.join(REPO, "data", "dataset.h5")
ARRAYS = ("ranges", "plan", "subgoal", "odom", "people", "people_mask", "cmd", "future", "episode", "driver",
          "future_ok")


class TrainError(Exception):
    pass


# --------------------------------------------------------------------------------------
# data

class Data:
    """One or several datasets in memory, concatenated (episode ids offset so that the episodes
    of every file stay distinct), split by episode over all of them."""

    def __init__(self, paths, val_fraction=0.1, seed=0, limit_episodes=0):
        paths = [paths] if isinstance(paths, str) else list(paths)
        self.paths = paths
        self.path = paths[0]
        self.files = []   # per dataset: path, samples, episodes (with samples)
        parts, keep, offset = [], [], 0
        for path in paths:
            left = limit_episodes - len(keep) if limit_episodes else 0
            if limit_episodes and left <= 0:
                break
            arrays, kept, num_episodes = self._read(path, left)
            arrays["episode"] = arrays["episode"] + np.int32(offset)
            parts.append(arrays)
            keep.extend(int(k) + offset for k in kept)
            self.files.append({"path": path, "samples": int(len(arrays["episode"])), "episodes": len(kept)})
            offset += num_episodes
        self.arrays = parts[0] if len(parts) == 1 else {name: np.concatenate([p[name] for p in parts])
                                                        for name in ARRAYS}
        keep = np.asarray(keep, dtype=np.int64)
        if len(keep) < 2:
            raise TrainError(f"{', '.join(paths)}: {len(keep)} episode(s) with samples; need at least 2 for a split")
        rng = np.random.default_rng(seed)
        order = rng.permutation(keep)
        n_val = max(1, int(round(val_fraction * len(keep))))
        self.val_episodes = np.sort(order[:n_val])
        self.train_episodes = np.sort(order[n_val:])
        ep = self.arrays["episode"]
        self.train_idx = np.nonzero(np.isin(ep, self.train_episodes))[0]
        self.val_idx = np.nonzero(np.isin(ep, self.val_episodes))[0]
        self.num_samples = len(ep)
        self.num_episodes = len(keep)

    def _read(self, path, limit_episodes):
        """(arrays of the file's first episodes with samples, their episode rows, rows in its table)."""
        from dln.learning.dataset import open_dataset, read_column
        if not os.path.exists(path):
            raise TrainError(f"{path}: no such dataset (build it with scripts/build_dataset)")
        try:
            h5, spec = open_dataset(path)
        except (OSError, ValueError) as e:
            raise TrainError(f"{path}: {e}")
        with h5:
            ours = F.FeatureSpec().fingerprint()
            if self.files and spec.fingerprint() != self.spec.fingerprint():
                raise TrainError(f"{path}: features {spec.fingerprint()} differ from those of {self.paths[0]} "
                                 f"({self.spec.fingerprint()}); all datasets need the same features")
            if spec.fingerprint() != ours:
                raise TrainError(f"{path}: features {spec.fingerprint()} differ from dln/learning/features.py "
                                 f"({ours}); rebuild the dataset")
            self.spec = spec
            first = h5["episodes/first"][:]
            count = h5["episodes/count"][:]
            keep = np.nonzero(count > 0)[0]
            if limit_episodes:
                keep = keep[:limit_episodes]
            n = int(first[keep[-1]] + count[keep[-1]]) if len(keep) else 0
            try:
                arrays = {name: read_column(h5, name, n) for name in ARRAYS}
            except ValueError as e:  # a column missing from a schema 2 file
                raise TrainError(str(e))
        return arrays, keep, len(first)

    def stage_indices(self, name):
        """(training, validation) sample indices of a stage: the local planner learns future poses,
        so only samples whose future is the expert's own motion (future_ok); the controllers learn
        the expert's command at each state, which every sample has."""
        if name != "lp":
            return self.train_idx, self.val_idx
        ok = self.arrays["future_ok"] == 1
        return self.train_idx[ok[self.train_idx]], self.val_idx[ok[self.val_idx]]

    def tensors(self, idx, names):
        import torch
        return {name: torch.from_numpy(self.arrays[name][idx].astype(np.float32)) for name in names}


def dataset_sha256(path):
    return P.file_sha256(path)


# --------------------------------------------------------------------------------------
# stages

class Stage:
    """One training problem: parameters, a loss on a batch of sample indices, what to save."""

    def __init__(self, name, module, params, loss_fn, indices, frozen_eval=()):
        self.name = name
        self.module = module
        self.params = [p for p in params if p.requires_grad]
        self.loss_fn = loss_fn          # (idx, train: bool) -> scalar loss tensor
        self.train_idx, self.val_idx = indices  # the samples it trains and validates on
        self.frozen_eval = frozen_eval  # submodules kept in eval mode (frozen BatchNorm statistics)

    def train_mode(self, on):
        self.module.train(on)
        for m in self.frozen_eval:
            m.eval()


def _mse(pred, target, scale):
    return (((pred - target) / scale) ** 2).mean()


def _load_init(module, state, name):
    """Loads --init weights into a fresh module (TrainError when they do not fit)."""
    try:
        module.load_state_dict(state)
    except RuntimeError as e:
        raise TrainError(f"--init: stage {name}'s weights do not fit this network "
                         f"({str(e).strip().splitlines()[0]})")


def make_controller(name, data, spec, init_state=None):
    """GC (stage 1) or TC: lidar + the method's goal input (policy.INPUTS) -> the expert's (v, w)."""
    import torch
    from dln.learning import nets
    model = P.build_eager(name, spec)
    if init_state is not None:
        _load_init(model, init_state, name)
    inputs = P.INPUTS[name]
    scale = torch.tensor([nets.V_SCALE, nets.W_SCALE])

    def loss(idx, train):
        b = data.tensors(idx, inputs + ("cmd",))
        cmd, _ = model(*(b[k] for k in inputs))
        return _mse(cmd, b["cmd"], scale)
    return Stage(name, model, model.parameters(), loss, data.stage_indices(name))


def _batched(n, size=1000):
    for s in range(0, n, size):
        yield np.arange(s, min(n, s + size))


def lidar_map_cache(data, lidar, scale, samples=None):
    """The frozen lidar ResNet's map (float16) of `samples` (sorted indices; None: every sample),
    row k for samples[k]."""
    import torch
    samples = np.arange(data.num_samples) if samples is None else samples
    out = np.empty((len(samples), lidar.out_dim), dtype=np.float16)
    lidar.eval()
    with torch.no_grad():
        for rows in _batched(len(samples)):
            r = torch.from_numpy(data.arrays["ranges"][samples[rows]].astype(np.float32))
            out[rows] = lidar(r * scale).numpy().astype(np.float16)
    return out


def make_lp(data, spec, gc_state, odom_dropout=0.0, init_state=None):
    """Stage 2, on the samples with future_ok only. odom_dropout: the fraction of training
    samples whose odometry input is set to (0, 0), the value a standing robot reports, so the
    planner cannot learn to copy the robot's current motion (a stalled robot would then predict
    staying put). init_state (--init): the planner's starting weights; the lidar ResNet is
    always this run's stage 1 (gc_state)."""
    import torch
    from dln.learning import nets
    model = nets.LocalPlanner(spec)
    if init_state is not None:
        _load_init(model, init_state, "lp")
    model.lidar.load_state_dict({k[len("lidar."):]: v for k, v in gc_state.items() if k.startswith("lidar.")})
    for p in model.lidar.parameters():
        p.requires_grad_(False)
    indices = data.stage_indices("lp")
    used = np.union1d(*indices)  # only these samples' maps are cached
    row = np.full(data.num_samples, -1, dtype=np.int64)
    row[used] = np.arange(len(used))
    t0 = time.time()
    cache = lidar_map_cache(data, model.lidar, model.scales.lidar, used)
    print(f"train lp: lidar ResNet map of {len(used)} samples cached in {time.time() - t0:.0f} s",
          file=sys.stderr, flush=True)
    scale = torch.tensor([nets.POSITION_SCALE, nets.POSITION_SCALE, 1.0, 1.0])

    def loss(idx, train):
        b = data.tensors(idx, ("plan", "odom", "people", "people_mask", "future"))
        odom = b["odom"]
        if train and odom_dropout > 0.0:
            odom = odom * (torch.rand(odom.shape[0], 1) >= odom_dropout).to(odom.dtype)
        f_r = model.f_r(torch.from_numpy(cache[row[idx]].astype(np.float32)))
        local_plan, _ = model.decode(model.plan_features(b["plan"]), f_r, odom, b["people"], b["people_mask"])
        return _mse(local_plan, b["future"], scale)
    return Stage("lp", model, model.parameters(), loss, indices, frozen_eval=(model.lidar,))


def make_vc(data, spec, lp_state, init_state=None):
    """Stage 3: the velocity controller on the frozen local planner (this run's stage 2)."""
    import torch
    from dln.learning import nets
    planner = nets.LocalPlanner(spec)
    planner.load_state_dict(lp_state)
    planner.eval()
    model = nets.VelocityController(spec)
    if init_state is not None:
        _load_init(model, init_state, "vc")
    n = data.num_samples
    f_r_all = np.empty((n, 512), np.float32)
    f_g_all = np.empty((n, 512), np.float32)
    plan_all = np.empty((n, spec.future_steps, 4), np.float32)
    t0 = time.time()
    with torch.no_grad():
        for idx in _batched(n):
            b = data.tensors(idx, ("ranges", "plan", "odom", "people", "people_mask"))
            f_g = planner.plan_features(b["plan"])
            f_r = planner.lidar_features(b["ranges"])
            local_plan, _ = planner.decode(f_g, f_r, b["odom"], b["people"], b["people_mask"])
            f_r_all[idx], f_g_all[idx], plan_all[idx] = f_r.numpy(), f_g.numpy(), local_plan.numpy()
    print(f"train vc: local planner outputs of {n} samples cached in {time.time() - t0:.0f} s",
          file=sys.stderr, flush=True)
    scale = torch.tensor([nets.V_SCALE, nets.W_SCALE])

    def loss(idx, train):
        cmd, _ = model(torch.from_numpy(plan_all[idx]), torch.from_numpy(f_r_all[idx]),
                       torch.from_numpy(f_g_all[idx]))
        return _mse(cmd, torch.from_numpy(data.arrays["cmd"][idx].astype(np.float32)), scale)
    return Stage("vc", model, model.parameters(), loss, data.stage_indices("vc")), planner


# --------------------------------------------------------------------------------------
# the loop

def _save_atomic(obj, path):
    import torch
    tmp = path + ".partial"
    torch.save(obj, tmp)
    os.replace(tmp, path)


def evaluate(stage, idx, batch=1000):
    import torch
    stage.train_mode(False)
    total, n = 0.0, 0
    with torch.no_grad():
        for s in range(0, len(idx), batch):
            part = idx[s:s + batch]
            total += float(stage.loss_fn(part, False)) * len(part)
            n += len(part)
    return total / max(n, 1)


def run_stage(stage, data, cfg, out_dir, log, progress=True):
    """Trains `stage` for cfg['epochs'], resuming from OUT/STAGE/checkpoint.pt. Returns the
    checkpoint dict (with 'best')."""
    import torch
    from dln.progress import bar as progress_bar
    stage_dir = os.path.join(out_dir, stage.name)
    os.makedirs(stage_dir, exist_ok=True)
    ckpt_path = os.path.join(stage_dir, "checkpoint.pt")
    opt = torch.optim.Adam(stage.params, lr=cfg["lr"])
    ckpt = None
    if os.path.exists(ckpt_path):
        ckpt = torch.load(ckpt_path)
        changed = _changed(ckpt["config"], cfg)
        if changed:
            raise TrainError(f"{ckpt_path}: trained with other settings ({_describe(changed)}); "
                             f"use --restart {stage.name} or another --out")
        stage.module.load_state_dict(ckpt["state"])
        opt.load_state_dict(ckpt["optimizer"])
        if _complete(ckpt, cfg):
            print(f"train {stage.name}: done ({ckpt['epoch']} epochs, best epoch {ckpt['best']['epoch']} "
                  f"val {ckpt['best']['val']:.5f}), skipped", file=sys.stderr, flush=True)
            return ckpt
        ckpt["config"] = cfg  # more epochs than before: training goes on
        print(f"train {stage.name}: resuming after epoch {ckpt['epoch']}", file=sys.stderr, flush=True)
    else:
        ckpt = {"config": cfg, "epoch": 0, "history": [], "best": {"epoch": 0, "val": math.inf, "state": None}}
    val_idx = stage.val_idx
    if cfg["val_max"] and len(val_idx) > cfg["val_max"]:
        val_idx = np.sort(np.random.default_rng(cfg["seed"]).choice(val_idx, cfg["val_max"], replace=False))
    if ckpt["epoch"] == 0 and not ckpt["history"]:
        _epoch_zero(stage, ckpt, cfg, val_idx, opt, ckpt_path, log)
        plot_curves(out_dir)
    for epoch in range(ckpt["epoch"] + 1, cfg["epochs"] + 1):
        if _complete(ckpt, cfg):
            print(f"train {stage.name}: converged: no better validation loss in the {cfg['patience']} epochs "
                  f"after epoch {ckpt['best']['epoch']} (val {ckpt['best']['val']:.5f}); stopped after epoch "
                  f"{ckpt['epoch']}", file=sys.stderr, flush=True)
            break
        t0 = time.time()
        rng = np.random.default_rng(cfg["seed"] * 1000 + epoch)
        idx = rng.permutation(stage.train_idx)
        if cfg["samples_per_epoch"]:
            idx = idx[:cfg["samples_per_epoch"]]
        batches = [idx[s:s + cfg["batch"]] for s in range(0, len(idx), cfg["batch"])]
        stage.train_mode(True)
        running, seen = 0.0, 0
        bar = progress_bar(batches, desc=f"{stage.name} {epoch}/{cfg['epochs']}", unit="batch", leave=False,
                           disable=not progress)
        for part in bar:
            loss = stage.loss_fn(np.sort(part), True)
            if not torch.isfinite(loss):
                raise TrainError(f"train {stage.name}: loss became {float(loss)} at epoch {epoch}")
            opt.zero_grad()
            loss.backward()
            opt.step()
            running += float(loss) * len(part)
            seen += len(part)
            bar.set_postfix(loss=f"{running / seen:.4f}")
        bar.close()
        train_loss = running / max(seen, 1)
        val = evaluate(stage, val_idx)
        seconds = time.time() - t0
        best = val < ckpt["best"]["val"]
        if best:
            ckpt["best"] = {"epoch": epoch, "val": val,
                            "state": {k: v.detach().clone() for k, v in stage.module.state_dict().items()}}
        ckpt["epoch"] = epoch
        ckpt["history"].append({"epoch": epoch, "train": train_loss, "val": val, "seconds": seconds})
        ckpt["state"] = stage.module.state_dict()
        ckpt["optimizer"] = opt.state_dict()
        _save_atomic(ckpt, ckpt_path)
        line = {"stage": stage.name, "epoch": epoch, "epochs": cfg["epochs"], "train_loss": train_loss,
                "val_loss": val, "best": best, "samples": len(idx), "seconds": round(seconds, 1)}
        log.write(json.dumps(line) + "\n")
        log.flush()
        print(f"train {stage.name}: epoch {epoch}/{cfg['epochs']} train {train_loss:.5f} val {val:.5f}"
              f"{' (best)' if best else ''} {seconds:.0f} s", file=sys.stderr, flush=True)
        plot_curves(out_dir)
    return ckpt


def _epoch_zero(stage, ckpt, cfg, val_idx, opt, ckpt_path, log):
    """The validation loss before training. Weights from --init are a trained model: they count
    as epoch 0's best (kept if training does not beat them, exported after --epochs STAGE=0) and
    their loss on this data gets a log line."""
    v0 = evaluate(stage, val_idx)
    ckpt["history"].append({"epoch": 0, "train": None, "val": v0, "seconds": 0.0})
    if "init" in cfg:
        ckpt["best"] = {"epoch": 0, "val": v0,
                        "state": {k: v.detach().clone() for k, v in stage.module.state_dict().items()}}
        log.write(json.dumps({"stage": stage.name, "epoch": 0, "epochs": cfg["epochs"], "train_loss": None,
                              "val_loss": v0, "best": True, "samples": 0, "seconds": 0.0, "init": True}) + "\n")
        log.flush()
        print(f"train {stage.name}: the --init weights: val {v0:.5f}", file=sys.stderr, flush=True)
    ckpt["state"] = stage.module.state_dict()
    ckpt["optimizer"] = opt.state_dict()
    _save_atomic(ckpt, ckpt_path)


def _complete(ckpt, cfg):
    """A stage is done after cfg's epochs, or earlier when --patience is set and the best
    validation loss is that many epochs old (the convergence rule)."""
    patience = cfg.get("patience", 0)
    return ckpt["epoch"] >= cfg["epochs"] or bool(patience and ckpt["epoch"] - ckpt["best"]["epoch"] >= patience)


def _finished(out_dir, name, cfg):
    """The checkpoint of a stage already trained with these settings, else None."""
    import torch
    path = os.path.join(out_dir, name, "checkpoint.pt")
    if not os.path.exists(path):
        return None
    ckpt = torch.load(path)
    return ckpt if not _changed(ckpt["config"], cfg) and _complete(ckpt, cfg) else None


def _changed(old, new):
    """Settings that differ, except when to stop (the epoch count and the patience: raising
    them resumes training)."""
    return sorted(k for k in set(old) | set(new) if k not in ("epochs", "patience") and old.get(k) != new.get(k))


OPTION_OF = {"dataset_sha256": "--dataset", "init": "--init", "samples_per_epoch": "--samples-per-epoch",
             "val_fraction": "--val-fraction", "val_max": "--val-max", "limit_episodes": "--limit-episodes",
             "odom_dropout": "--odom-dropout"}


def _describe(changed):
    """The changed settings with the option that sets each, e.g. "dataset_sha256 (--dataset)"."""
    return ", ".join(f"{k} ({OPTION_OF[k]})" if k in OPTION_OF else k for k in changed)


def plot_curves(out_dir):
    import torch
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    histories = {}
    for name in STAGES:
        path = os.path.join(out_dir, name, "checkpoint.pt")
        if os.path.exists(path):
            histories[name] = torch.load(path)["history"]
    if not histories:
        return
    fig, axes = plt.subplots(1, len(histories), figsize=(4.2 * len(histories), 3.4), squeeze=False)
    for ax, (name, hist) in zip(axes[0], histories.items()):
        ep = [h["epoch"] for h in hist if h["train"] is not None]
        ax.plot(ep, [h["train"] for h in hist if h["train"] is not None], "-o", ms=3, label="train")
        ax.plot([h["epoch"] for h in hist], [h["val"] for h in hist], "-s", ms=3, label="validation")
        ax.set_yscale("log")
        ax.set_title(STAGE_TITLE[name], fontsize=10)
        ax.set_xlabel("epoch")
        ax.set_ylabel("L2 loss (network units)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    tmp = os.path.join(out_dir, "curves.partial.png")
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    os.replace(tmp, os.path.join(out_dir, "curves.png"))


# --------------------------------------------------------------------------------------
# export

def _stage_summary(ckpt, indices):
    hist = [h for h in ckpt["history"] if h["train"] is not None]
    out = {"epochs": ckpt["epoch"], "best_epoch": ckpt["best"]["epoch"], "best_val_loss": ckpt["best"]["val"],
           "final_train_loss": hist[-1]["train"] if hist else None,
           "seconds": round(sum(h["seconds"] for h in hist), 1),
           "samples_per_epoch": ckpt["config"]["samples_per_epoch"] or "all", "lr": ckpt["config"]["lr"],
           "batch": ckpt["config"]["batch"], "odom_dropout": ckpt["config"].get("odom_dropout", 0.0),
           "train_samples": int(len(indices[0])), "val_samples": int(len(indices[1]))}
    if "init" in ckpt["config"]:
        out["init"] = ckpt["config"]["init"]
    return out


def export_all(ckpts, data, spec, export_dir, training_info):
    from dln.learning import nets
    rng = np.random.default_rng(0)
    sample_idx = np.sort(rng.choice(data.val_idx, min(256, len(data.val_idx)), replace=False))
    samples = {k: data.arrays[k][sample_idx].astype(np.float32) for k in P.INPUTS["proposed"] + ("subgoal",)}
    cards = {}
    plan = []
    if "gc" in ckpts:
        plan.append(("gc", [("gc", ckpts["gc"])]))
    if "tc" in ckpts:
        plan.append(("tc", [("tc", ckpts["tc"])]))
    if "lp" in ckpts and "vc" in ckpts:
        plan.append(("proposed", [("gc", ckpts.get("gc")), ("lp", ckpts["lp"]), ("vc", ckpts["vc"])]))
    for method, stages in plan:
        untrained = [name for name, c in stages if c and c["best"]["state"] is None]
        if untrained:
            raise TrainError(f"{method}: stage {', '.join(untrained)} has no trained weights (0 epochs from "
                             f"scratch); train it or use --init")
        if method == "proposed":
            lp = nets.LocalPlanner(spec)
            lp.load_state_dict(ckpts["lp"]["best"]["state"])
            vc = nets.VelocityController(spec)
            vc.load_state_dict(ckpts["vc"]["best"]["state"])
            model = nets.ProposedPolicy(lp, vc)
        else:
            model = P.build_eager(method, spec)
            model.load_state_dict(ckpts[method]["best"]["state"])
        extra = {"training": dict(training_info, stages={name: _stage_summary(c, data.stage_indices(name))
                                                         for name, c in stages if c})}
        card = P.export(model, method, os.path.join(export_dir, method), samples, extra, spec, repo=REPO)
        cards[method] = card
        print(f"train: exported {method} -> {os.path.join(export_dir, method)}: stock {P.POLICY_FILE} "
              f"({card['file_bytes'] / 1e6:.1f} MB) and accelerated {P.ACCELERATED_FILE} "
              f"({card['accelerated']['file_bytes'] / 1e6:.1f} MB), {card['parameters']} parameters, "
              f"forms differ by {card['forms_max_abs_diff']:.1e}", file=sys.stderr, flush=True)
    return cards


# --------------------------------------------------------------------------------------
# CLI

def _per_stage(text, defaults, kind):
    out = dict(defaults)
    if not text:
        return out
    for item in text.split(","):
        key, _, value = item.partition("=")
        if key not in STAGES or not value:
            raise TrainError(f"--{kind}: expected STAGE=N with STAGE in {', '.join(STAGES)}, got {item!r}")
        out[key] = int(value)
    return out


def parse_args(argv=None):
    p = argparse.ArgumentParser(prog="scripts/train", description=__doc__.split("\n")[0])
    p.add_argument("--dataset", action="append", default=None, metavar="H5[,H5...]",
                   help="dataset(s), repeatable or comma-separated: concatenated, split by episode over all "
                   "(default data/dataset.h5)")
    p.add_argument("--init", default=None, metavar="DIR",
                   help="start every stage from the best weights of another training output DIR "
                   "(DIR/STAGE/checkpoint.pt) instead of scratch, e.g. to fine-tune in a DAgger iteration")
    p.add_argument("--out", default=os.path.join(REPO, "data", "train"), help="checkpoints, log, curves")
    p.add_argument("--export", default=None, help="policy folders go here (default OUT/models); "
                   "'--export models' replaces the shipped weights")
    p.add_argument("--stages", default=",".join(STAGES), help="subset of gc,lp,vc,tc (lp needs gc, vc needs lp)")
    p.add_argument("--epochs", default="", help="per stage, e.g. gc=6,lp=20 (defaults %s)" % DEFAULT_EPOCHS)
    p.add_argument("--patience", default="", help="per stage, e.g. gc=5: stop a stage once its validation loss "
                   "has not improved for that many epochs (0 = run every epoch; default 0)")
    p.add_argument("--samples-per-epoch", default="", help="per stage, 0 = all (defaults %s)" % DEFAULT_SAMPLES)
    p.add_argument("--odom-dropout", type=float, default=0.5,
                   help="stage lp: fraction of training samples with the odometry input set to (0, 0) "
                   "(default 0.5, as the shipped proposed policy; 0 = the paper's plain cloning)")
    p.add_argument("--batch", type=int, default=300)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--val-fraction", type=float, default=0.1, help="episodes held out for validation")
    p.add_argument("--val-max", type=int, default=8000, help="validation samples evaluated per epoch (0 = all)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    p.add_argument("--limit-episodes", type=int, default=0, help="use only the first N episodes (tests)")
    p.add_argument("--restart", default="", help="stages to train again from scratch (their checkpoints go)")
    p.add_argument("--no-export", action="store_true")
    p.add_argument("--no-progress", action="store_true")
    return p.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    try:
        return _main(args)
    except (TrainError, P.ModelError) as e:
        print(f"train: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("train: interrupted; finished epochs are kept (rerun to resume)", file=sys.stderr)
        return 130


def _dataset_paths(args):
    """--dataset, repeatable and comma-separated, in the order given (default data/dataset.h5)."""
    paths = [p.strip() for item in (args.dataset or [DEFAULT_DATASET]) for p in item.split(",") if p.strip()]
    if not paths:
        raise TrainError("--dataset: no dataset named")
    return paths


def _rel(path):
    return os.path.relpath(os.path.abspath(path), REPO)


def _training_info(data, digests, args):
    """The training record of train.log's first line and the model cards: every dataset with
    its SHA-256 ("dataset" and "dataset_sha256": comma-separated in that order), the split, --init."""
    files = [{"path": _rel(f["path"]), "sha256": d, "samples": f["samples"], "episodes": f["episodes"]}
             for f, d in zip(data.files, digests)]
    info = {"dataset": ", ".join(f["path"] for f in files), "dataset_sha256": ", ".join(digests),
            "datasets": files, "samples": int(data.num_samples), "episodes": int(data.num_episodes),
            "train_episodes": int(len(data.train_episodes)), "val_episodes": int(len(data.val_episodes)),
            "train_samples": int(len(data.train_idx)), "val_samples": int(len(data.val_idx)),
            "split": f"by episode, seed {args.seed}, {args.val_fraction:g} held out", "loss": "L2 (network units)",
            "optimizer": "Adam"}
    if args.init:
        info["init"] = _rel(args.init)
    return info


def _weights_sha256(state):
    import hashlib
    h = hashlib.sha256()
    for k in sorted(state):
        h.update(k.encode())
        h.update(state[k].detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()


def _init_states(init_dir, stages):
    """--init DIR: {stage: (best weights of DIR/STAGE/checkpoint.pt, their record for the
    stage's settings)} for every stage trained in this run."""
    import torch
    if not init_dir:
        return {}
    if not os.path.isdir(init_dir):
        raise TrainError(f"--init {init_dir}: no such training folder")
    out = {}
    for name in stages:
        path = os.path.join(init_dir, name, "checkpoint.pt")
        if not os.path.exists(path):
            raise TrainError(f"--init {init_dir}: {path} missing (stage {name} was not trained there)")
        try:
            best = torch.load(path)["best"]
        except Exception as e:  # noqa: BLE001 - a damaged or foreign file, in one line
            raise TrainError(f"--init {init_dir}: {path} unreadable ({type(e).__name__}: {e})")
        if best.get("state") is None:
            raise TrainError(f"--init {init_dir}: {path} holds no trained weights (0 epochs)")
        out[name] = (best["state"], {"checkpoint": _rel(path), "best_epoch": int(best["epoch"]),
                                     "weights_sha256": _weights_sha256(best["state"])})
    return out


def _stage_cfg(name, args, epochs, samples, dataset_id, init, patience=None):
    cfg = {"epochs": epochs[name], "samples_per_epoch": samples[name], "batch": args.batch, "lr": args.lr,
           "seed": args.seed, "val_fraction": args.val_fraction, "val_max": args.val_max,
           "dataset_sha256": dataset_id, "limit_episodes": args.limit_episodes}
    if name == "lp" and args.odom_dropout > 0.0:
        cfg["odom_dropout"] = args.odom_dropout  # absent when 0: older checkpoints still resume
    if name in init:
        cfg["init"] = init[name][1]  # absent without --init, for the same reason
    if patience and patience.get(name):
        cfg["patience"] = patience[name]
    return cfg


def _make_stage(name, data, spec, ckpts, args, init):
    state = init[name][0] if name in init else None
    if name == "lp":
        stage = make_lp(data, spec, ckpts["gc"]["best"]["state"], args.odom_dropout, state)
    elif name == "vc":
        stage, _ = make_vc(data, spec, ckpts["lp"]["best"]["state"], state)
    else:
        stage = make_controller(name, data, spec, state)
    if not len(stage.train_idx) or not len(stage.val_idx):
        raise TrainError(f"stage {name}: {len(stage.train_idx)} training and {len(stage.val_idx)} validation samples"
                         + (" with future_ok = 1" if name == "lp" else "") + "; need both")
    return stage


def _stage_samples_line(name, stage, data, epochs, samples):
    per_epoch = min(samples[name], len(stage.train_idx)) if samples[name] else len(stage.train_idx)
    line = (f"train {name}: {STAGE_TITLE[name]}, {epochs[name]} epochs of {per_epoch} samples; "
            f"uses {len(stage.train_idx)} training / {len(stage.val_idx)} validation samples")
    if name == "lp":
        line += f" with future_ok = 1 (of {len(data.train_idx)} / {len(data.val_idx)})"
    return line


def _main(args):
    import torch
    stages = [s for s in args.stages.split(",") if s]
    for s in stages:
        if s not in STAGES:
            raise TrainError(f"--stages: unknown stage {s!r} (expected {', '.join(STAGES)})")
    epochs = _per_stage(args.epochs, DEFAULT_EPOCHS, "epochs")
    samples = _per_stage(args.samples_per_epoch, DEFAULT_SAMPLES, "samples-per-epoch")
    patience = _per_stage(args.patience, {s: 0 for s in STAGES}, "patience")
    paths = _dataset_paths(args)
    init = _init_states(args.init, stages)
    torch.set_num_threads(max(1, args.threads))
    os.makedirs(args.out, exist_ok=True)
    for s in [s for s in args.restart.split(",") if s]:
        path = os.path.join(args.out, s, "checkpoint.pt")
        if os.path.exists(path):
            os.remove(path)
    t_start = time.time()
    data = Data(paths, args.val_fraction, args.seed, args.limit_episodes)
    spec = data.spec
    digests = [dataset_sha256(f["path"]) for f in data.files]
    dataset_id = digests[0] if len(digests) == 1 else digests  # one dataset: as checkpoints always had it
    info = _training_info(data, digests, args)
    commit = P.git_commit(REPO)
    print(f"train: {data.num_samples} samples in {data.num_episodes} episodes ({len(data.train_idx)} train / "
          f"{len(data.val_idx)} validation, split by episode); commit {commit}", file=sys.stderr, flush=True)
    for f, d in zip(data.files, digests):
        print(f"train: dataset {f['path']}: {f['samples']} samples, {f['episodes']} episodes, sha256 {d[:16]}",
              file=sys.stderr, flush=True)
    log = open(os.path.join(args.out, "train.log"), "a")
    log.write(json.dumps({"start": time.strftime("%Y-%m-%dT%H:%M:%S"), "commit": commit, "args": vars(args),
                          "epochs": epochs, "samples_per_epoch": samples, "data": info,
                          "init": {name: rec for name, (_, rec) in init.items()},
                          "feature_fingerprint": spec.fingerprint(), "torch": torch.__version__,
                          "threads": torch.get_num_threads()}) + "\n")
    log.flush()
    ckpts = {}
    for i, name in enumerate(STAGES):
        if name not in stages:
            path = os.path.join(args.out, name, "checkpoint.pt")
            if os.path.exists(path):
                ckpts[name] = torch.load(path)
            continue
        cfg = _stage_cfg(name, args, epochs, samples, dataset_id, init, patience)
        need = {"lp": "gc", "vc": "lp"}.get(name)
        if need:
            if need not in ckpts:
                raise TrainError(f"stage {name} needs stage {need}'s checkpoint (run --stages {need} first)")
            if ckpts[need]["best"]["state"] is None:
                raise TrainError(f"stage {name} needs stage {need}'s trained weights (it ran 0 epochs from scratch)")
            cfg[need + "_best_epoch"] = ckpts[need]["best"]["epoch"]
        done = _finished(args.out, name, cfg)
        if done is not None:
            ckpts[name] = done
            print(f"train {name}: done ({done['epoch']} epochs, best epoch {done['best']['epoch']} "
                  f"val {done['best']['val']:.5f}), skipped", file=sys.stderr, flush=True)
            continue
        torch.manual_seed(args.seed * 100 + i)
        stage = _make_stage(name, data, spec, ckpts, args, init)
        print(_stage_samples_line(name, stage, data, epochs, samples), file=sys.stderr, flush=True)
        ckpts[name] = run_stage(stage, data, cfg, args.out, log, progress=not args.no_progress)
    total = time.time() - t_start
    trained = sum(sum(h["seconds"] for h in c["history"]) for c in ckpts.values())
    print(f"train: stages {', '.join(stages)} done in {total / 60:.1f} min this run "
          f"({trained / 60:.1f} min of epochs in all checkpoints)", file=sys.stderr, flush=True)
    if not args.no_export:
        export_all(ckpts, data, spec, args.export or os.path.join(args.out, "models"), info)
    log.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
