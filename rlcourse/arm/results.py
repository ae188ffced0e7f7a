"""The §5.1 results that lecture 08 loads instead of training (MDGPS takes minutes; the lecture has seconds).

``python -m rlcourse.arm.results`` runs the §5.1 experiment of :mod:`rlcourse.arm.experiment` at its default
configuration (the one ``rlcourse bench arm`` measures: shared iLQR and vision pre-training, then MDGPS for the
tgt, img and blind policies) and writes ``data/arm/section51.npz``: each policy's end-effector paths and final
distances on the 6 train and 4 test conditions, its cost per GPS iteration, the img policy's target estimates along
its paths, the iLQR pre-training cost curves, and the frozen vision network's weights. :func:`load_section_51`
reads it back.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from rlcourse.arm.experiment import ArmExperimentConfig, shared_pretraining, train_policy
from rlcourse.arm.gps import run_policy
from rlcourse.arm.model import conditions
from rlcourse.arm.policies import FeaturePointNet, vision_inputs

SECTION_51 = Path(__file__).resolve().parents[2] / "data" / "arm" / "section51.npz"
SECTION_51_KINDS = ("tgt", "img", "blind")
SPLITS = ("train", "test")
_NET = "net/"  # prefix of the vision network's tensors in the archive


def section_51(config: ArmExperimentConfig | None = None) -> dict[str, np.ndarray]:
    """Run §5.1 and return its results as arrays (the archive's entries, see :func:`load_section_51`)."""
    config = ArmExperimentConfig() if config is None else config
    shared = shared_pretraining(config)
    out: dict[str, np.ndarray] = {
        "lqr_costs": np.array(shared.lqr_costs),
        "vision_error": np.array(shared.vision_error),
        "pretraining_seconds": np.array(shared.seconds),
    }
    for kind in SECTION_51_KINDS:
        run = train_policy(kind, (20, 20), shared, config)
        net = shared.net if kind == "img" else None
        out[f"{kind}/policy_costs"] = np.array(run.result.policy_costs)
        out[f"{kind}/trajectory_costs"] = np.array(run.result.trajectory_costs)
        out[f"{kind}/seconds"] = np.array(run.seconds)
        for split in SPLITS:
            chosen = conditions(split)
            X, _ = run_policy(run.result.policy, kind, chosen, net)
            targets = np.array([c.target for c in chosen])
            out[f"{kind}/{split}/states"] = X
            out[f"{kind}/{split}/distance"] = np.linalg.norm(X[:, -1, 4:6] - targets, axis=1)
            if kind == "img":  # what the policy saw: the vision network's target estimate at every step
                n, T, _ = X.shape
                seen = vision_inputs(shared.net, X[..., :2].reshape(-1, 2), np.repeat(targets, T, axis=0))
                out[f"img/{split}/estimates"] = seen["img"].reshape(n, T, 2)
    out.update({_NET + name: tensor.numpy() for name, tensor in shared.net.state_dict().items()})
    return out


def save_section_51(path: Path = SECTION_51, config: ArmExperimentConfig | None = None) -> Path:
    """Run §5.1 and write its results to ``path`` (a compressed .npz)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **section_51(config))
    return path


@dataclass
class Section51:
    """The shipped §5.1 results. ``states[kind][split]`` (n, T, 6), ``distance[kind][split]`` (n,) final
    end-effector distances, ``policy_costs[kind]`` per GPS iteration, ``estimates[split]`` (n, T, 2) the img
    policy's target estimates, ``lqr_costs`` (6, iterations) iLQR pre-training, ``vision_error`` (world units)."""

    states: dict[str, dict[str, np.ndarray]]
    distance: dict[str, dict[str, np.ndarray]]
    policy_costs: dict[str, np.ndarray]
    trajectory_costs: dict[str, np.ndarray]
    estimates: dict[str, np.ndarray]
    lqr_costs: np.ndarray
    vision_error: float
    net_state: dict[str, torch.Tensor]

    def net(self) -> FeaturePointNet:
        """The frozen, pre-trained vision network (evaluation mode)."""
        net = FeaturePointNet()
        net.load_state_dict(self.net_state)
        return net.eval()


def load_section_51(path: Path = SECTION_51) -> Section51:
    """Read the archive written by :func:`save_section_51`."""
    with np.load(path) as data:
        d = {name: data[name] for name in data.files}
    per_kind = lambda key: {k: {s: d[f"{k}/{s}/{key}"] for s in SPLITS} for k in SECTION_51_KINDS}
    return Section51(
        states=per_kind("states"),
        distance=per_kind("distance"),
        policy_costs={k: d[f"{k}/policy_costs"] for k in SECTION_51_KINDS},
        trajectory_costs={k: d[f"{k}/trajectory_costs"] for k in SECTION_51_KINDS},
        estimates={s: d[f"img/{s}/estimates"] for s in SPLITS},
        lqr_costs=d["lqr_costs"],
        vision_error=float(d["vision_error"]),
        net_state={n[len(_NET) :]: torch.from_numpy(v) for n, v in d.items() if n.startswith(_NET)},
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rlcourse.arm.results", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=SECTION_51, help=f"the archive (default {SECTION_51})")
    parser.add_argument("--quick", action="store_true", help="the smoke-test configuration (seconds, not minutes)")
    args = parser.parse_args(argv)
    from rlcourse.arm.experiment import QUICK

    path = save_section_51(args.out, QUICK if args.quick else None)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


def committed_figures(benchmark: str) -> dict[str, dict]:
    """The committed output of ``rlcourse bench NAME --json`` (data/bench/NAME.json): each figure by its name."""
    import json

    path = SECTION_51.parents[1] / "bench" / f"{benchmark}.json"
    return {f["name"]: f for f in json.loads(path.read_text())["figures"]}
