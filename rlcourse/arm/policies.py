"""The neural policies of §5.1/§5.2 and the vision network that feeds them (torch).

* ``spatial_softmax`` / ``feature_points``: the soft-argmax of Levine et al. (thesis eq. 4.1) — per feature map c,
  s_cij = exp(a_cij) / Σ_i'j' exp(a_ci'j') and the expected image position f_c = Σ_ij s_cij (x_j, y_i).
* ``FeaturePointNet``: 3 convolutions (7 × 7 stride 2, 5 × 5, 5 × 5; ReLU), the soft-argmax of its 10 maps, and
  3 fully connected layers that estimate the target (and the elbow and the end effector) from the 20 feature
  coordinates; pre-trained on images of random targets and arm poses (thesis §5.1), then frozen.
* ``MLPPolicy``: joint state (+ target, estimated target or feature points) → torques, hidden ReLU layers of 20
  units (the thesis's 2 × 20), linear output.

Policy kinds (what is appended to the joint state x): ``"tgt"`` the true target, ``"blind"`` nothing, ``"img"`` the
target estimated from the image (the thesis's *tgt, n* vision network), ``"fp"`` the 20 feature coordinates.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from rlcourse.arm.model import MAX_TORQUE, TARGETS, joint_positions
from rlcourse.arm.render import HALF_EXTENT, render_arm

KINDS = ("tgt", "img", "blind", "fp")
N_FEATURES = 10  # feature maps of the last convolution (thesis §5.2: "all 10 features")
VISION_OUTPUTS = 6  # target, elbow, end effector (x, y) each
TARGET_BOX = (np.array([5.0, 5.0]), np.array([15.0, 25.0]))  # pre-training targets: a box around the two targets


def spatial_softmax(activations: torch.Tensor) -> torch.Tensor:
    """s_cij = exp(a_cij) / Σ_i'j' exp(a_ci'j') over each map of (B, C, H, W)."""
    b, c, h, w = activations.shape
    return torch.softmax(activations.reshape(b, c, h * w), dim=-1).reshape(b, c, h, w)


def feature_points(activations: torch.Tensor) -> torch.Tensor:
    """The expected position (x, y) of each map's spatial softmax, (B, C, 2) in [−1, 1]: x = −1 at the left
    edge, y = −1 at the top row (image coordinates)."""
    s = spatial_softmax(activations)
    h, w = activations.shape[-2:]
    xs = torch.linspace(-1.0, 1.0, w, dtype=s.dtype)
    ys = torch.linspace(-1.0, 1.0, h, dtype=s.dtype)
    return torch.stack([(s.sum(dim=2) * xs).sum(dim=-1), (s.sum(dim=3) * ys).sum(dim=-1)], dim=-1)


def _mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class FeaturePointNet(nn.Module):
    """Image (B, 3, 64, 64) in [0, 1] → feature points (B, 10, 2) → estimate of (target, elbow, end effector)."""

    def __init__(self, channels: int = 16):
        super().__init__()
        self.convs = nn.Sequential(
            nn.Conv2d(3, channels, 7, stride=2, padding=3),
            nn.ReLU(),
            nn.BatchNorm2d(channels),  # batch normalisation after each activation, as the thesis's network
            nn.Conv2d(channels, channels, 5, padding=2),
            nn.ReLU(),
            nn.BatchNorm2d(channels),
            nn.Conv2d(channels, N_FEATURES, 5, padding=2),
            nn.BatchNorm2d(N_FEATURES),
        )
        self.head = _mlp([2 * N_FEATURES, 40, 40, VISION_OUTPUTS])
        # a learned inverse temperature (Levine et al.'s α): small initial activations give a flat softmax whose
        # expected position hardly moves, so the maps start sharp
        self.log_alpha = nn.Parameter(torch.tensor(float(np.log(10.0))))

    def features(self, images: torch.Tensor) -> torch.Tensor:
        return feature_points(self.log_alpha.exp() * self.convs(images)).flatten(1)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(images))


def _to_tensor(images: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(images).permute(0, 3, 1, 2).float() / 255.0


def _normalise_positions(points: np.ndarray) -> np.ndarray:
    return (points - TARGETS.mean(axis=0)) / HALF_EXTENT  # world → roughly [−1, 1] for the regression


def render_batch(angles: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Camera images (n, 64, 64, 3) of n arm poses and targets."""
    return np.stack([render_arm(a, g) for a, g in zip(angles, targets)])


def pretrain_vision(
    n_images: int = 3000, epochs: int = 10, seed: int = 0, batch_size: int = 64, lr: float = 3e-3
) -> tuple[FeaturePointNet, float]:
    """Train the vision network on images of random arm poses and targets to estimate target, elbow and end
    effector (mean squared error of normalised positions, Adam); return it with the held-out error of its target
    estimate (world units, on 500 further images)."""
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    n = n_images + 500
    angles = np.stack([rng.uniform(-np.pi, 0, n), rng.uniform(-np.pi, np.pi, n)], axis=1)
    targets = rng.uniform(*TARGET_BOX, size=(n, 2))
    elbow, tip = joint_positions(angles)
    labels = torch.from_numpy(_normalise_positions(np.stack([targets, elbow, tip], axis=1)).reshape(n, -1)).float()
    images = _to_tensor(render_batch(angles, targets))
    net = FeaturePointNet()
    optimiser = torch.optim.Adam(net.parameters(), lr=lr)
    order = np.random.default_rng(seed + 1)
    for _ in range(epochs):
        for idx in np.array_split(order.permutation(n_images), max(1, n_images // batch_size)):
            loss = ((net(images[idx]) - labels[idx]) ** 2).mean()
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
    net.eval()
    with torch.no_grad():
        estimate = net(images[n_images:])[:, :2].numpy() * HALF_EXTENT + TARGETS.mean(axis=0)
    return net, float(np.linalg.norm(estimate - targets[n_images:], axis=1).mean())


@torch.no_grad()
def vision_inputs(net: FeaturePointNet, angles: np.ndarray, targets: np.ndarray) -> dict[str, np.ndarray]:
    """What the frozen vision network sees in the images of poses and targets: ``"fp"`` its 20 feature coordinates,
    ``"img"`` its target estimate (world units), in batches of 500 images."""
    fps, estimates = [], []
    for idx in np.array_split(np.arange(len(angles)), max(1, len(angles) // 500)):
        f = net.features(_to_tensor(render_batch(angles[idx], targets[idx])))
        fps.append(f.numpy())
        estimates.append(net.head(f)[:, :2].numpy() * HALF_EXTENT + TARGETS.mean(axis=0))
    return {"fp": np.concatenate(fps), "img": np.concatenate(estimates)}


def policy_inputs(kind: str, states: np.ndarray, targets: np.ndarray, net: FeaturePointNet | None = None) -> np.ndarray:
    """The input of a policy of ``kind`` for states (n, 6) at targets (n, 2): x, then what the kind adds."""
    if kind not in KINDS:
        raise ValueError(f"a policy kind is one of {KINDS}, got {kind!r}")
    if kind in ("img", "fp") and net is None:
        raise ValueError(f"a {kind!r} policy sees through a vision network: pass net=")
    extra = {
        "tgt": lambda: targets,
        "blind": lambda: np.zeros((len(states), 0)),
        "img": lambda: vision_inputs(net, states[:, :2], targets)["img"],
        "fp": lambda: vision_inputs(net, states[:, :2], targets)["fp"],
    }[kind]()
    return np.concatenate([states, extra], axis=1).astype(np.float32)


class MLPPolicy(nn.Module):
    """μ(o) = MAX_TORQUE · MLP((o − mean) / std): inputs standardised with statistics of the first training data."""

    def __init__(self, input_dim: int, hidden: tuple[int, ...] = (20, 20), seed: int = 0):
        super().__init__()
        torch.manual_seed(seed)
        self.net = _mlp([input_dim, *hidden, 2])
        self.register_buffer("mean", torch.zeros(input_dim))
        self.register_buffer("std", torch.ones(input_dim))
        self.fitted = False

    def forward(self, inputs: torch.Tensor) -> torch.Tensor:
        return MAX_TORQUE * self.net((inputs - self.mean) / self.std)

    def act(self, inputs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return self(torch.from_numpy(np.asarray(inputs, dtype=np.float32))).numpy().astype(float)

    def fit(self, inputs: np.ndarray, actions: np.ndarray, epochs: int, seed: int, lr: float = 3e-3) -> float:
        """Supervised regression on (input, action) pairs, mean squared error in units of MAX_TORQUE (Adam, batches
        of 64); returns the last epoch's mean loss."""
        x = torch.from_numpy(np.asarray(inputs, dtype=np.float32))
        y = torch.from_numpy(np.asarray(actions, dtype=np.float32)) / MAX_TORQUE
        if not self.fitted:  # the standardisation is fixed once, so later GPS iterations warm-start the same net
            self.mean.copy_(x.mean(0))
            self.std.copy_(x.std(0) + 1e-3)
            self.fitted = True
        optimiser = torch.optim.Adam(self.net.parameters(), lr=lr)
        rng = np.random.default_rng(seed)
        for _ in range(epochs):
            losses = []
            for idx in np.array_split(rng.permutation(len(x)), max(1, len(x) // 64)):
                loss = ((self(x[idx]) / MAX_TORQUE - y[idx]) ** 2).mean()
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
                losses.append(loss.item())
        return float(np.mean(losses))
