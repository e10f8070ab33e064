"""The networks of the paper (III-B to III-D) and its two learned baselines (IV), in PyTorch.

Every module takes the arrays of ``dln.learning.features`` in their physical units (metres,
radians, m/s) and returns physical units: the scaling to network units is a fixed part of
each model (buffers from the FeatureSpec, see ``InputScales``), so the navigation node and
the dataset feed exactly what ``dln.learning.features`` produces. Every ``forward`` returns its
outputs and its attention coefficients (the baselines return no attention) and changes no
state: no running statistics are updated in eval mode, nothing is cached.

Inputs (B = batch):
  ranges      [B, beams]            lidar_input (m, in [0, lidar_clip])
  subgoal     [B, 3]                subgoal_input (angle rad, distance m, relative yaw rad)
  plan        [B, plan_points, 2]   plan_input (G in the robot frame, m)
  odom        [B, 2]                odom_input (v m/s, w rad/s)
  people      [B, P, 2k]            PeopleHistory.features (m, robot frame)
  people_mask [B, P]                1 = a real person
Outputs:
  cmd [B, 2] (v m/s, w rad/s, not clamped: the node clamps); local plan L [B, 5, 4]
  (x m, y m, cos, sin at t+1..t+5 s in the robot frame); attention a [B, 4] over
  (f_g, f_r, f_h, f_o), b [B, 3] over (f_l, f_r, f_g).

Choices the paper leaves open (also in docs/learning.md):
- The lidar ResNet (Pfeiffer et al. 2017) ends in the flattened 40 x 64 map (2560 values),
  which Pfeiffer's Goal Controller concatenates with the goal. f_r in R^512 of the local
  planner is one FC+ReLU on that map (trained in stage 2; the convolutions come from stage 1
  and stay frozen: "optimize for the rest of this component").
- PointNet f_h: per-person MLP 2k-64-128-1024 (ReLU), max-pool over the rows whose mask is
  1 (no person at all: zeros), FC 1024-512 + ReLU.
- The velocity controller uses the local planner's f_r and f_g (the same features, frozen
  in stage 3) and the predicted L; its "small" layer has 32 units.
- Network units: ranges / lidar_clip; positions / 5 m; v / 0.6 m/s, w / 1.2 rad/s; angles /
  pi; sub-goal distance / subgoal_clip. L's x, y are predicted / 5 m, its cos, sin as is.
"""
from typing import List, Tuple

import torch
from torch import nn

from dln.learning.features import FeatureSpec

POSITION_SCALE = 5.0     # m: positions (G, people, L) are divided by this
V_SCALE = 0.6            # m/s: the robot's limit
W_SCALE = 1.2            # rad/s


class Linear(nn.Linear):
    """nn.Linear (same parameters, same state dict) whose batch-1 path is a matrix-vector
    product: Debian's torch uses a generic BLAS whose GEMM is ~4x slower than its GEMV for a
    single row (0.72 vs 0.16 ms for the 2563x1024 layer), and the robot runs batch 1."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.dim() == 2 and x.shape[0] == 1:
            return torch.addmv(self.bias, self.weight, x[0]).unsqueeze(0)
        return nn.functional.linear(x, self.weight, self.bias)


def _mlp(sizes, last_relu=True) -> nn.Sequential:
    layers = []
    for i in range(len(sizes) - 1):
        layers.append(Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2 or last_relu:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class InputScales(nn.Module):
    """Physical units -> network units (fixed buffers, part of every exported model)."""

    def __init__(self, spec: FeatureSpec):
        super().__init__()
        self.register_buffer("lidar", torch.tensor(1.0 / spec.lidar_clip))
        self.register_buffer("position", torch.tensor(1.0 / POSITION_SCALE))
        self.register_buffer("odom", torch.tensor([1.0 / V_SCALE, 1.0 / W_SCALE]))
        self.register_buffer("subgoal", torch.tensor([1.0 / 3.141592653589793, 1.0 / spec.subgoal_clip,
                                                      1.0 / 3.141592653589793]))
        self.register_buffer("cmd", torch.tensor([V_SCALE, W_SCALE]))


class ResidualBlock(nn.Module):
    def __init__(self, channels: int = 64):
        super().__init__()
        self.conv1 = nn.Conv1d(channels, channels, 3, padding=1, bias=False)
        self.bn1 = nn.BatchNorm1d(channels)
        self.conv2 = nn.Conv1d(channels, channels, 3, padding=1, bias=False)
        self.bn2 = nn.BatchNorm1d(channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = torch.relu(self.bn1(self.conv1(x)))
        return torch.relu(self.bn2(self.conv2(y)) + x)


class LidarResNet(nn.Module):
    """Pfeiffer et al. 2017: conv 1x7/64/stride 3, max-pool 3/3, two residual blocks, avg-pool
    3/3, flatten. Input: ranges already in network units [B, beams]; output [B, out_dim]."""

    def __init__(self, beams: int = 1080, channels: int = 64):
        super().__init__()
        self.conv = nn.Conv1d(1, channels, 7, stride=3, padding=3, bias=False)
        self.bn = nn.BatchNorm1d(channels)
        self.pool = nn.MaxPool1d(3, 3)
        self.block1 = ResidualBlock(channels)
        self.block2 = ResidualBlock(channels)
        self.avg = nn.AvgPool1d(3, 3)
        length = (beams + 2 * 3 - 7) // 3 + 1
        length = length // 3
        length = length // 3
        self.out_dim = channels * length  # 64 x 40 = 2560 for 1080 beams

    def forward(self, r: torch.Tensor) -> torch.Tensor:
        x = torch.relu(self.bn(self.conv(r.unsqueeze(1))))
        x = self.pool(x)
        x = self.block2(self.block1(x))
        return torch.flatten(self.avg(x), 1)


class GoalController(nn.Module):
    """GC (Pfeiffer et al. 2017): lidar ResNet map + sub-goal, concatenated, FC 1024-1024-512-2."""

    def __init__(self, spec: FeatureSpec = None):
        super().__init__()
        spec = spec or FeatureSpec()
        self.scales = InputScales(spec)
        self.lidar = LidarResNet(spec.beams)
        self.head = nn.Sequential(_mlp([self.lidar.out_dim + 3, 1024, 1024, 512]), Linear(512, 2))

    def forward(self, ranges: torch.Tensor, subgoal: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        r = self.lidar(ranges * self.scales.lidar)
        out = self.head(torch.cat([r, subgoal * self.scales.subgoal], 1))
        return out * self.scales.cmd, torch.zeros(ranges.shape[0], 0, dtype=ranges.dtype, device=ranges.device)


class TrajectoryController(nn.Module):
    """TC: lidar ResNet map + G (flattened), concatenated, the GC's head."""

    def __init__(self, spec: FeatureSpec = None):
        super().__init__()
        spec = spec or FeatureSpec()
        self.scales = InputScales(spec)
        self.lidar = LidarResNet(spec.beams)
        self.head = nn.Sequential(_mlp([self.lidar.out_dim + 2 * spec.plan_points, 1024, 1024, 512]),
                                  Linear(512, 2))

    def forward(self, ranges: torch.Tensor, plan: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        r = self.lidar(ranges * self.scales.lidar)
        g = torch.flatten(plan, 1) * self.scales.position
        out = self.head(torch.cat([r, g], 1))
        return out * self.scales.cmd, torch.zeros(ranges.shape[0], 0, dtype=ranges.dtype, device=ranges.device)


class PeoplePointNet(nn.Module):
    """f_h: shared MLP per person row, max-pool over real rows only, FC 512. A padded row
    (mask 0) cannot change the output whatever it holds."""

    def __init__(self, row_dim: int, width: int = 1024, out: int = 512):
        super().__init__()
        self.width = width
        self.rows = _mlp([row_dim, 64, 128, width])
        self.fc = _mlp([width, out])

    def forward(self, people: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        if people.shape[0] == 1:
            # the robot's case: run the shared MLP on the real rows only (the same max, and
            # no work at all for the padding, which is most rows most of the time)
            real = torch.nonzero(mask[0] > 0.5).squeeze(1)
            if real.numel() == 0:
                return self.fc(torch.zeros(1, self.width, dtype=people.dtype, device=people.device))
            return self.fc(self.rows(people[0].index_select(0, real)).max(0, keepdim=True)[0])
        h = self.rows(people)                                  # [B, P, width], >= 0 after ReLU
        m = (mask > 0.5).unsqueeze(2)
        # ReLU outputs are >= 0, so zeroing padded rows before the max leaves the real rows'
        # max unchanged and gives 0 when nobody is there
        pooled = torch.where(m, h, torch.zeros_like(h)).max(1)[0]
        return self.fc(pooled)


class Attention(nn.Module):
    """a = softmax(W2 relu(W1 concat(f_1..f_n))) (paper eq. 1)."""

    def __init__(self, n: int, dim: int = 512, hidden: int = 128):
        super().__init__()
        self.w1 = Linear(n * dim, hidden)
        self.w2 = Linear(hidden, n)

    def forward(self, concat: torch.Tensor) -> torch.Tensor:
        return torch.softmax(self.w2(torch.relu(self.w1(concat))), 1)


def weighted_concat(features: List[torch.Tensor], weights: torch.Tensor) -> torch.Tensor:
    """[w_1 f_1, ..., w_n f_n] (each f_i [B, D], weights [B, n]) -> [B, n D]: the paper's
    f_c. One stack and one product instead of n slices, n products and a concatenation (the
    same products, bit for bit; fewer TorchScript ops per call)."""
    return (torch.stack(features, 1) * weights.unsqueeze(2)).flatten(1)


class LocalPlanner(nn.Module):
    """III-B: f_g, f_r, f_h, f_o fused by attention a, head FC 512-256-64 + linear to L."""

    def __init__(self, spec: FeatureSpec = None):
        super().__init__()
        spec = spec or FeatureSpec()
        self.future_steps = spec.future_steps
        self.scales = InputScales(spec)
        self.lidar = LidarResNet(spec.beams)
        self.f_r = _mlp([self.lidar.out_dim, 512])
        self.f_g = _mlp([2 * spec.plan_points, 32, 512])
        self.f_h = PeoplePointNet(spec.people_dim)
        self.f_o = _mlp([2, 32, 512])
        self.attention = Attention(4)
        self.head = nn.Sequential(_mlp([2048, 512, 256, 64]), Linear(64, 4 * spec.future_steps))
        # L: x, y in network units, cos and sin as they are
        self.register_buffer("plan_scale", torch.tensor([POSITION_SCALE, POSITION_SCALE, 1.0, 1.0]))

    def lidar_features(self, ranges: torch.Tensor) -> torch.Tensor:
        return self.f_r(self.lidar(ranges * self.scales.lidar))

    def plan_features(self, plan: torch.Tensor) -> torch.Tensor:
        return self.f_g(torch.flatten(plan, 1) * self.scales.position)

    def decode(self, f_g: torch.Tensor, f_r: torch.Tensor, odom: torch.Tensor, people: torch.Tensor,
               people_mask: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        f_h = self.f_h(people * self.scales.position, people_mask)
        f_o = self.f_o(odom * self.scales.odom)
        a = self.attention(torch.cat([f_g, f_r, f_h, f_o], 1))
        f_c = weighted_concat([f_g, f_r, f_h, f_o], a)
        out = self.head(f_c).view(-1, self.future_steps, 4)
        return out * self.plan_scale, a

    def forward(self, ranges: torch.Tensor, plan: torch.Tensor, odom: torch.Tensor, people: torch.Tensor,
                people_mask: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        return self.decode(self.plan_features(plan), self.lidar_features(ranges), odom, people, people_mask)


class VelocityController(nn.Module):
    """III-C: f_l = MLP(L) 20-32-512; attention b over (f_l, f_r, f_g); head FC 512-128-32 +
    linear to (v, w). f_r and f_g are the local planner's."""

    def __init__(self, spec: FeatureSpec = None):
        super().__init__()
        spec = spec or FeatureSpec()
        self.scales = InputScales(spec)
        self.f_l = _mlp([4 * spec.future_steps, 32, 512])
        self.attention = Attention(3)
        self.head = nn.Sequential(_mlp([1536, 512, 128, 32]), Linear(32, 2))
        self.register_buffer("plan_scale", torch.tensor([1.0 / POSITION_SCALE, 1.0 / POSITION_SCALE, 1.0, 1.0]))

    def forward(self, local_plan: torch.Tensor, f_r: torch.Tensor, f_g: torch.Tensor
                ) -> Tuple[torch.Tensor, torch.Tensor]:
        f_l = self.f_l(torch.flatten(local_plan * self.plan_scale, 1))
        b = self.attention(torch.cat([f_l, f_r, f_g], 1))
        f_v = weighted_concat([f_l, f_r, f_g], b)
        return self.head(f_v) * self.scales.cmd, b


class ProposedPolicy(nn.Module):
    """The proposed system: local planner -> velocity controller, one forward per tick.
    Returns (cmd [B, 2], L [B, 5, 4], a [B, 4], b [B, 3])."""

    def __init__(self, planner: LocalPlanner, controller: VelocityController):
        super().__init__()
        self.planner = planner
        self.controller = controller

    def forward(self, ranges: torch.Tensor, plan: torch.Tensor, odom: torch.Tensor, people: torch.Tensor,
                people_mask: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        f_g = self.planner.plan_features(plan)
        f_r = self.planner.lidar_features(ranges)
        local_plan, a = self.planner.decode(f_g, f_r, odom, people, people_mask)
        cmd, b = self.controller(local_plan, f_r, f_g)
        return cmd, local_plan, a, b


def parameter_count(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())
