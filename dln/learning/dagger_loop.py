"""scripts/dagger: closed-loop imitation (DAgger, Ross et al. 2011) with the privileged expert.

Iteration 0 is plain cloning: the expert's demonstrations (scripts/collect, or --base-dataset),
the dataset, the three stages and TC trained from scratch. Iteration i >= 1:
  1. collect  each learner (proposed, GC, TC) drives its own share of fresh training
              scenarios (--collect-suites, default E4), the expert answering every tick
              beside it and taking over for segments (beta_i of the time by mixing, and
              whenever the learner stalls or is pinned):
              scripts/collect --method dagger
  2. dataset  the new bags -> OUT/iter_i/dataset.h5 (every episode, reached or not)
  3. train    every stage on all datasets so far (aggregation), initialised from iteration
              i-1's weights (fine-tuning): scripts/train --dataset d0,..,di --init
  4. validate the new policies on the validation scenarios (scripts/evaluate --split val);
              never on the test suites
  5. row      one row of OUT/dagger.csv and OUT/dagger.md: samples, wall time per phase,
              validation RG / C / PS of proposed, GC and TC

Resumable after a kill at any point: each phase's tool is resumable itself, and
OUT/state.json records the phases that finished (with their wall time), so a rerun goes on
with the first unfinished one; a rerun with other settings is refused, except more epochs (or a
fine-tuning rate for the training phases not yet done). --ship copies the policies of the iteration that validation
chose (best proposed RG, then fewer C, then fewer PS) into models/.
"""
import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import time

from dln import REPO
from dln.episodes import options as O

LEARNERS = ("proposed", "gc", "tc")
PHASES = ("collect", "dataset", "train", "validate")
VAL_SUITES = "E1,E2,E3,E4,V7"
ROW_FIELDS = ["iteration", "beta", "episodes", "new_samples", "total_samples", "expert_fraction", "collect_min",
              "dataset_min", "train_min", "validate_min"] + [
    f"{m}_{k}" for m in LEARNERS for k in ("rg_pct", "c", "ps")]


class DaggerError(Exception):
    pass


def log(msg):
    print(f"dagger: {msg}", flush=True)


class Loop:
    def __init__(self, args):
        self.args = args
        self.out = os.path.abspath(args.out)
        os.makedirs(self.out, exist_ok=True)
        self.state_path = os.path.join(self.out, "state.json")
        self.state = self._load_state()

    # -- state --------------------------------------------------------------------------
    def _load_state(self):
        if not os.path.exists(self.state_path):
            return {"settings": self._settings(), "done": {}}
        try:
            with open(self.state_path) as f:
                state = json.load(f)
        except (OSError, ValueError) as e:
            raise DaggerError(f"{self.state_path}: unreadable ({e}); move it away to start again")
        old, new = state.get("settings", {}), self._settings()
        # more epochs may be asked for later (scripts/train continues a stage); nothing else
        changed = sorted(k for k in new if old.get(k) != new[k] and k not in ("epochs", "finetune_epochs", "patience"))
        if changed:
            raise DaggerError(f"{self.state_path}: settings differ from the run in progress: {', '.join(changed)} "
                              f"(was {', '.join(f'{k}={old.get(k)!r}' for k in changed)}); use another --out")
        return state

    def _settings(self):
        a = self.args
        return {"per_iteration": a.per_iteration, "beta": a.beta, "beta_decay": a.beta_decay,
                "base_dataset": os.path.abspath(a.base_dataset) if a.base_dataset else "",
                "epochs": a.epochs, "finetune_epochs": a.finetune_epochs, "patience": a.patience,
                "samples_per_epoch": a.samples_per_epoch,
                "learners": a.learners, "val_suites": a.val_suites}

    def _save_state(self):
        tmp = self.state_path + ".partial"
        with open(tmp, "w") as f:
            json.dump(self.state, f, indent=1, sort_keys=True)
        os.replace(tmp, self.state_path)

    def done(self, i, phase):
        return f"{i}:{phase}" in self.state["done"]

    def mark(self, i, phase, seconds, **extra):
        self.state["done"][f"{i}:{phase}"] = {"seconds": round(seconds, 1), **extra}
        self._save_state()

    # -- paths --------------------------------------------------------------------------
    def it_dir(self, i):
        return os.path.join(self.out, f"iter_{i}")

    def dataset(self, i):
        if i == 0 and self.args.base_dataset:
            return os.path.abspath(self.args.base_dataset)
        return os.path.join(self.it_dir(i), "dataset.h5")

    def models(self, i):
        return os.path.join(self.it_dir(i), "models")

    def beta(self, i):
        return 1.0 if i == 0 else self.args.beta * self.args.beta_decay ** (i - 1)

    # -- phases -------------------------------------------------------------------------
    def run_tool(self, argv, what):
        log(f"{what}: {' '.join(os.path.relpath(a, REPO) if a.startswith(REPO) else a for a in argv)}")
        rc = subprocess.call(argv, cwd=REPO)
        if rc != 0:
            raise DaggerError(f"{what} failed (exit status {rc}); rerun scripts/dagger to resume")

    def collect(self, i):
        demos = os.path.join(self.it_dir(i), "demos")
        tool = os.path.join(REPO, "scripts", "collect")
        if i == 0:
            self.run_tool([tool, "--out", demos, *O.engine_argv(self.args)], "iteration 0: collect")
            return
        from dln.worlds import generator
        learners = self.args.learners.split(",")
        suites = self.collect_suites(i).split(",")
        share = self.args.per_iteration // len(learners)
        for k, learner in enumerate(learners):
            for suite in suites:
                # fresh training scenarios of each suite for every iteration and learner
                offset = ((i - 1) * self.args.per_iteration + k * share) % len(generator.suite_seeds(suite, "train"))
                self.run_tool([tool, "--method", "dagger", "--policy", learner, "--models", self.models(i - 1),
                               "--beta", f"{self.beta(i):.4f}", "--dagger-param", f"seed={i}", "--suites", suite,
                               "--offset", str(offset), "--limit", str(max(1, share // len(suites))),
                               *O.engine_argv(self.args), "--out", demos],
                              f"iteration {i}: collect ({learner} drives, {suite})")

    def collect_suites(self, i):
        """The training suites iteration i collects on: --collect-suites when the iteration
        starts, kept in state.json so that a resumed iteration goes on with the same ones."""
        chosen = self.state.setdefault("collect_suites", {})
        if str(i) not in chosen:
            chosen[str(i)] = self.args.collect_suites
            self._save_state()
        elif chosen[str(i)] != self.args.collect_suites:
            log(f"iteration {i}: collecting on {chosen[str(i)]} as it started (not --collect-suites "
                f"{self.args.collect_suites})")
        return chosen[str(i)]

    def build(self, i):
        demos = os.path.join(self.it_dir(i), "demos")
        argv = [os.path.join(REPO, "scripts", "build_dataset"), "--bags", os.path.join(demos, "bags"),
                "--out", self.dataset(i), "--index", os.path.join(self.it_dir(i), "dataset_index.csv")]
        if i == 0:
            argv += ["--outcomes", "reached"]   # plain cloning: the successful demonstrations only
        self.run_tool(argv, f"iteration {i}: dataset")

    def train(self, i):
        datasets = ",".join(self.dataset(k) for k in range(i + 1))
        for k in range(i + 1):
            if not os.path.exists(self.dataset(k)):
                raise DaggerError(f"{self.dataset(k)}: missing dataset of iteration {k}")
        argv = [os.path.join(REPO, "scripts", "train"), "--dataset", datasets, "--out",
                os.path.join(self.it_dir(i), "train"), "--export", self.models(i)]
        if i == 0:
            argv += ["--epochs", self.args.epochs]
        else:
            argv += ["--epochs", self.args.finetune_epochs, "--init", os.path.join(self.it_dir(i - 1), "train"),
                     "--lr", repr(self.args.finetune_lr)]
        if self.args.samples_per_epoch:
            argv += ["--samples-per-epoch", self.args.samples_per_epoch]
        if self.args.patience:
            argv += ["--patience", self.args.patience]
        self.run_tool(argv, f"iteration {i}: train")

    def validate(self, i):
        # the validation scenarios are generated once (V7's take seconds each) and copied into
        # each iteration's evaluation folder, where scripts/evaluate looks for them first
        cache = os.path.join(self.out, "val_scenarios")
        if not os.path.isdir(cache):
            from dln.worlds import generator
            os.makedirs(cache + ".partial", exist_ok=True)
            for suite in self.args.val_suites.split(","):
                for k, seed in enumerate(generator.suite_seeds(suite, "val")):
                    name = generator.scenario_name(suite, "val", k)
                    generator.write_scenario(generator.generate(suite, seed, name=name),
                                             os.path.join(cache + ".partial", name + ".yaml"))
            os.replace(cache + ".partial", cache)
        scen = os.path.join(self.it_dir(i), "val", "scenarios")
        os.makedirs(scen, exist_ok=True)
        for f in os.listdir(cache):
            if not os.path.exists(os.path.join(scen, f)):
                shutil.copy(os.path.join(cache, f), os.path.join(scen, f))
        self.run_tool([os.path.join(REPO, "scripts", "evaluate"), "--split", "val", "--suites", self.args.val_suites,
                       "--methods", ",".join(LEARNERS), "--models", self.models(i), *O.engine_argv(self.args),
                       "--out", os.path.join(self.it_dir(i), "val")],
                      f"iteration {i}: validate")

    # -- the table ----------------------------------------------------------------------
    def val_scores(self, i):
        """{method: (rg %, C, PS)} pooled over the validation suites, from evaluate's episodes.csv."""
        path = os.path.join(self.it_dir(i), "val", "episodes.csv")
        scores = {}
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
        for m in LEARNERS:
            rs = [r for r in rows if r["method"] == m and r.get("outcome")]
            if rs:
                rg = 100.0 * sum(r["reached"] == "True" for r in rs) / len(rs)
                scores[m] = (round(rg, 1), sum(int(r["c_events"] or 0) for r in rs),
                             sum(int(r["ps_events"] or 0) for r in rs))
        return scores

    def row(self, i):
        import h5py
        d = self.state["done"]
        with h5py.File(self.dataset(i), "r") as h5:
            new = int(h5.attrs["num_samples"])
            episodes = int(h5.attrs["num_episodes"])
            frac = h5["episodes/expert_fraction"][:] if "episodes/expert_fraction" in h5 else None
        total = 0
        for k in range(i + 1):
            with h5py.File(self.dataset(k), "r") as h5:
                total += int(h5.attrs["num_samples"])
        r = {"iteration": i, "beta": round(self.beta(i), 4), "episodes": episodes, "new_samples": new,
             "total_samples": total,
             "expert_fraction": "" if frac is None or not len(frac) else round(float(frac.mean()), 3)}
        for phase in PHASES:
            r[f"{phase}_min"] = round(d.get(f"{i}:{phase}", {}).get("seconds", 0.0) / 60.0, 1)
        for m, (rg, c, ps) in self.val_scores(i).items():
            r.update({f"{m}_rg_pct": rg, f"{m}_c": c, f"{m}_ps": ps})
        return r

    def write_table(self):
        rows = [self.row(i) for i in range(self.args.iterations + 1) if self.done(i, "validate")]
        with open(os.path.join(self.out, "dagger.csv.partial"), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=ROW_FIELDS)
            w.writeheader()
            w.writerows(rows)
        os.replace(os.path.join(self.out, "dagger.csv.partial"), os.path.join(self.out, "dagger.csv"))
        lines = ["| iteration | beta | episodes | new samples | total samples | expert drove | wall (min): collect / "
                 "dataset / train / validate | proposed RG / C / PS | GC RG / C / PS | TC RG / C / PS |",
                 "|---|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            cells = [str(r["iteration"]), f"{r['beta']:g}", str(r["episodes"]), f"{r['new_samples']:,}",
                     f"{r['total_samples']:,}", "" if r["expert_fraction"] == "" else f"{100 * r['expert_fraction']:.0f} %",
                     " / ".join(f"{r[p + '_min']:.1f}" for p in PHASES)]
            cells += [" / ".join(str(r.get(f"{m}_{k}", "")) for k in ("rg_pct", "c", "ps")) for m in LEARNERS]
            lines.append("| " + " | ".join(cells) + " |")
        with open(os.path.join(self.out, "dagger.md"), "w") as f:
            f.write(f"Validation suites: {self.args.val_suites} (split val); RG in %, C and PS event counts.\n\n")
            f.write("\n".join(lines) + "\n")
        return rows

    # -- the loop -----------------------------------------------------------------------
    def run(self):
        for i in range(self.args.iterations + 1):
            for phase in PHASES:
                if self.done(i, phase):
                    continue
                if phase == "collect" and i == 0 and self.args.base_dataset:
                    self.mark(i, phase, 0.0, skipped="base dataset given")
                    continue
                if phase == "dataset" and i == 0 and self.args.base_dataset:
                    if not os.path.exists(self.dataset(0)):
                        raise DaggerError(f"--base-dataset {self.dataset(0)}: no such file")
                    self.mark(i, phase, 0.0, skipped="base dataset given")
                    continue
                t0 = time.time()
                getattr(self, {"dataset": "build"}.get(phase, phase))(i)
                self.mark(i, phase, time.time() - t0)
            rows = self.write_table()
            r = rows[-1]
            log(f"iteration {i} done: " + ", ".join(f"{m} RG {r.get(m + '_rg_pct', '?')} %" for m in LEARNERS) +
                f"; table {os.path.join(self.out, 'dagger.md')}")
        return 0

    def best(self):
        rows = [self.row(i) for i in range(self.args.iterations + 1) if self.done(i, "validate")]
        if not rows:
            raise DaggerError(f"{self.out}: no validated iteration yet")
        return max(rows, key=lambda r: (r.get("proposed_rg_pct", -1), -r.get("proposed_c", 0),
                                        -r.get("proposed_ps", 0)))["iteration"]

    def ship(self, dest, restock=True):
        """Copies the chosen iteration's policies into dest and signs their cards; with restock,
        each stock policy.pt is rebuilt from the accelerated form's weights (policy.restock), so
        both shipped forms compute the network that the validation measured."""
        i = self.best()
        for m in LEARNERS:
            src = os.path.join(self.models(i), m)
            if not os.path.exists(os.path.join(src, "card.json")):
                raise DaggerError(f"{src}: no exported policy")
        for m in LEARNERS:
            target = os.path.join(dest, m)
            tmp = target + ".partial"
            shutil.rmtree(tmp, ignore_errors=True)
            shutil.copytree(os.path.join(self.models(i), m), tmp)
            self._sign_card(os.path.join(tmp, "card.json"), i)
            if restock:
                self._restock(tmp, m)
            shutil.rmtree(target, ignore_errors=True)
            os.replace(tmp, target)
        log(f"shipped iteration {i} (chosen on the validation scenarios) to {dest}")
        return 0

    @staticmethod
    def _restock(folder, method):
        from dln.learning import policy
        try:
            card = policy.restock(folder, policy.recorded_samples())
        except policy.ModelError as e:
            raise DaggerError(str(e))
        log(f"{method}: stock form rebuilt from the accelerated one; the forms differ by "
            f"{card['forms_max_abs_diff']:.2g} at most on {card['parity_samples']} recorded samples")

    def _sign_card(self, card_path, i):
        """Adds to a shipped card the DAgger iterations its weights come from and the
        validation scores that chose them (the training block already names the datasets)."""
        with open(card_path) as f:
            card = json.load(f)
        rows = {r["iteration"]: r for r in (self.row(k) for k in range(i + 1) if self.done(k, "validate"))}
        card["dagger"] = {
            "iteration": i,
            "chosen_on": f"validation suites {self.args.val_suites} (split val): best proposed RG, "
                         "then fewer C, then fewer PS",
            "validation": {m: {k: rows[i].get(f"{m}_{k}") for k in ("rg_pct", "c", "ps")} for m in LEARNERS},
            "iterations": [{"iteration": k, "beta": round(self.beta(k), 4),
                            "collect_suites": "expert demonstrations" if k == 0 else
                            self.state.get("collect_suites", {}).get(str(k), "E4"),
                            "dataset": os.path.relpath(self.dataset(k), REPO),
                            "new_samples": rows[k]["new_samples"] if k in rows else None}
                           for k in range(i + 1)],
        }
        with open(card_path, "w") as f:
            json.dump(card, f, indent=2, sort_keys=True)
            f.write("\n")


def parse_args(argv=None):
    p = argparse.ArgumentParser(prog="scripts/dagger", description=__doc__.splitlines()[0])
    p.add_argument("--out", default=os.path.join(REPO, "data", "dagger"))
    p.add_argument("--iterations", type=int, default=3, help="DAgger iterations after plain cloning (default 3)")
    p.add_argument("--per-iteration", type=int, default=300, help="new episodes per iteration, shared by the learners")
    p.add_argument("--beta", type=float, default=0.5, help="beta_1: mean fraction the expert drives by mixing")
    p.add_argument("--beta-decay", type=float, default=0.5, help="beta_i = beta_1 * decay^(i-1)")
    p.add_argument("--base-dataset", default=None, help="iteration 0's dataset instead of collecting and building it")
    p.add_argument("--epochs", default="gc=8,lp=6,vc=15,tc=8", help="iteration 0 (scripts/train --epochs)")
    p.add_argument("--finetune-epochs", default="gc=3,lp=3,vc=5,tc=3", help="iterations >= 1, from the previous weights")
    p.add_argument("--finetune-lr", type=float, default=1e-4,
                   help="Adam's learning rate for iterations >= 1 (iteration 0 trains at scripts/train's 1e-3); "
                        "a fresh optimiser at the full rate first moves the weights away from their optimum")
    p.add_argument("--samples-per-epoch", default="", help="scripts/train --samples-per-epoch")
    p.add_argument("--patience", default="", help="scripts/train --patience: stop a stage N epochs after its best")
    p.add_argument("--learners", default=",".join(LEARNERS), help="who drives the DAgger episodes")
    p.add_argument("--collect-suites", default="E4",
                   help="training suites the learners drive in iterations >= 1, each learner's share split "
                        "evenly (E1-E4, R4); may change between iterations, each keeps the suites it started with")
    p.add_argument("--val-suites", default=VAL_SUITES)
    O.add_engine_args(p)   # passed on to the collect and validate phases
    p.add_argument("--ship", nargs="?", const=os.path.join(REPO, "models"), default=None, metavar="DIR",
                   help="copy the policies of the iteration validation chose into DIR (default models/) and stop")
    args = p.parse_args(argv)
    if not args.finetune_lr > 0:
        p.error("--finetune-lr must be > 0")
    if args.iterations < 0 or args.per_iteration < 1:
        p.error("--iterations must be >= 0 and --per-iteration >= 1")
    if not (0.0 <= args.beta <= 1.0) or not (0.0 <= args.beta_decay <= 1.0):
        p.error("--beta and --beta-decay must be in [0, 1]")
    if O.engine_problem(args):
        p.error(O.engine_problem(args))
    from dln.worlds import generator
    for suite in args.collect_suites.split(","):
        try:
            if not generator.suite_seeds(suite, "train"):
                p.error(f"--collect-suites: {suite} has no training scenarios")
        except KeyError as e:
            p.error(f"--collect-suites: {e.args[0]}")
    bad = [m for m in args.learners.split(",") if m not in LEARNERS]
    if bad:
        p.error(f"--learners: unknown {', '.join(bad)} (of {', '.join(LEARNERS)})")
    return args


def main(argv=None):
    args = parse_args(argv)
    try:
        loop = Loop(args)
        return loop.ship(os.path.abspath(args.ship)) if args.ship else loop.run()
    except DaggerError as e:
        print(f"dagger: error: {e}", file=sys.stderr, flush=True)
        return 1
    except KeyboardInterrupt:
        print("dagger: interrupted; rerun to resume", file=sys.stderr, flush=True)
        return 130


if __name__ == "__main__":
    sys.exit(main())
