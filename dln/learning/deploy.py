"""The accelerated form of a trained network (models/*/policy_accelerated.pt), and the way back
to a stock float32 model from it (stock_from_deployed).

At batch 1 (the robot) the policies are memory-bound: 4.6 M linear weights, 17.6 MB in
float32, stream from memory on every call (this CPU's L3 holds 8 MB), and torch runs the
lidar ResNet's small 1-D convolutions through a generic im2col path. ``deployable`` turns a
trained model (dln.learning.nets, float32, eval mode) into the same network computed by the C++
kernels of src/policy_kernels (TorchScript operators ``torch.ops.dln.*``):
- every Linear with at least ``INT8_MIN_WEIGHTS`` weights (the few large layers that hold
  80% of the proposed policy's weights and 99% of GC's and TC's) keeps int8 weights with
  one float32 scale per 64 (``Int8Linear``, ``dln::linear_q8``: int16 activations, exact
  int32 sums within a group); a quarter of float32's bytes;
- every other Linear keeps its weight as float16 (``HalfLinear``, ``dln::linear_f16``;
  products and sums stay float32). The small layers are the sensitive ones: measured on
  2,000 validation samples, int8 on all of them moved the proposed policy's command by up
  to 0.08, int8 on the large ones only by 0.0045 (float16 everywhere: 0.0048);
- the ReLU that follows a Linear is fused into its kernel;
- every lidar ResNet has its BatchNorms folded into the convolutions and runs
  ``dln::stem_conv_maxpool`` (conv 7/3 + ReLU + max-pool), ``dln::conv1d_k3_f43`` (conv 3
  + bias + skip + ReLU by Winograd's F(4, 3), filters transformed at deploy time) and
  ``dln::avg_pool3_flatten``.
Then the whole network runs as one operator (``FusedProposedPolicy``:
``dln::proposed_forward``; ``FusedGoalController``/``FusedTrajectoryController``:
``dln::concat_controller_forward``; src/policy_kernels/networks.hpp): the same kernels and
the same arithmetic as the modules' forward code (attention, PointNet's masking, heads),
without the TorchScript interpreter and the small tensor operations between the kernels
(0.15 ms of the proposed policy's call with warm caches, 0.2-0.3 ms with cold ones,
measured). The fused modules keep the
converted layers as their children (the same state dict as the layer-by-layer form, which
``deployable(model, fused=False)`` gives and the tests compare against). The deployed model's largest difference from the trained float32
one is measured at export and written into the model card (``deployed_max_abs_diff``); the
kernels themselves agree with torch's float32 operators on the rounded weights (and, for
int8, the rounded activations) to 1e-5 (test_deploy.py).

The operators live in build/lib/libdln_torch_ops.so (scripts/setup builds it); ``load_ops``
loads it once per process, before any deployed model is scripted or loaded.
"""
import copy
import os
from typing import List, Optional, Tuple

import torch
from torch import nn

from dln import REPO
from dln.learning import nets

OPS_LIBRARY = "libdln_torch_ops.so"
DEPLOY_FORMAT = "int8-large+float16-linear+fused-network/3"   # written into model cards
INT8_MIN_WEIGHTS = 400_000   # a Linear this large (out x in) is deployed as Int8Linear
INT8_GROUP = 64              # weights per int8 scale (src/policy_kernels kQ8Group)


class OpsError(Exception):
    """The kernel library is missing or unloadable (one line naming the file)."""


def ops_library_path() -> str:
    build = os.environ.get("DLN_BUILD_DIR") or os.path.join(REPO, "build")
    return os.path.join(build, "lib", OPS_LIBRARY)


_loaded = {}   # what this process registered: torch.ops is process-wide too


def load_ops(path: Optional[str] = None) -> str:
    """Registers torch.ops.dln.* in this process (idempotent); returns the library path.
    Asking for a different library once one is loaded is an OpsError: torch cannot swap
    operators in a running process."""
    path = os.path.abspath(path or ops_library_path())
    if _ops_loaded():
        first = _loaded.get("path")
        if first is not None and first != path:
            raise OpsError(f"{path}: another policy kernel library is already loaded in this process ({first})")
        return path
    if not os.path.exists(path):
        raise OpsError(f"{path}: policy kernel library missing (build it with scripts/setup)")
    try:
        torch.ops.load_library(path)
    except (OSError, RuntimeError) as e:
        raise OpsError(f"{path}: cannot load the policy kernel library ({str(e).splitlines()[0]})")
    if not _ops_loaded():
        raise OpsError(f"{path}: policy kernel library lacks dln::{'/'.join(OPS)} (out of date: rebuild with scripts/setup)")
    _loaded["path"] = path
    return path


OPS = ("linear_f16", "linear_q8", "conv1d_k3", "winograd_f43_weights", "conv1d_k3_f43", "stem_conv_maxpool",
       "avg_pool3_flatten", "proposed_forward", "concat_controller_forward")


def _ops_loaded() -> bool:
    try:
        for name in OPS:
            getattr(torch.ops.dln, name)
        return True
    except (RuntimeError, AttributeError):
        return False


class HalfLinear(nn.Module):
    """A trained Linear (+ the ReLU after it) with its weight stored as float16."""

    def __init__(self, linear: nn.Linear, relu: bool):
        super().__init__()
        self.relu = relu
        self.register_buffer("weight", linear.weight.detach().to(torch.float16).contiguous())
        bias = linear.bias.detach() if linear.bias is not None else torch.zeros(linear.out_features)
        self.register_buffer("bias", bias.to(torch.float32).clone())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.ops.dln.linear_f16(x, self.weight, self.bias, self.relu)


class Int8Linear(nn.Module):
    """A trained Linear (+ the ReLU after it) with int8 weights, one scale per group of 64
    inputs (symmetric: scale = max|w| / 127 over the group), rows zero-padded to a multiple
    of 64."""

    def __init__(self, linear: nn.Linear, relu: bool):
        super().__init__()
        self.relu = relu
        self.in_features = linear.in_features   # the rows are padded: the real width
        weight, scales = quantize_int8(linear.weight.detach().float())
        self.register_buffer("weight", weight)
        self.register_buffer("scales", scales)
        bias = linear.bias.detach() if linear.bias is not None else torch.zeros(linear.out_features)
        self.register_buffer("bias", bias.to(torch.float32).clone())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.ops.dln.linear_q8(x, self.weight, self.scales, self.bias, self.relu)


def quantize_int8(weight: torch.Tensor):
    """[out, in] float32 -> (int8 [out, padded_in], float32 scales [out, padded_in / 64])."""
    out, inp = weight.shape
    padded = -(-inp // INT8_GROUP) * INT8_GROUP
    groups = torch.nn.functional.pad(weight, (0, padded - inp)).view(out, padded // INT8_GROUP, INT8_GROUP)
    scales = groups.abs().amax(dim=2) / 127.0
    safe = torch.where(scales > 0, scales, torch.ones_like(scales))
    q = torch.round(groups / safe.unsqueeze(2)).clamp(-127, 127).to(torch.int8)
    return q.view(out, padded).contiguous(), scales.contiguous()


def dequantize_int8(weight: torch.Tensor, scales: torch.Tensor, inp: int) -> torch.Tensor:
    """The float32 [out, in] matrix an Int8Linear's weights stand for."""
    out, padded = weight.shape
    w = weight.float().view(out, padded // INT8_GROUP, INT8_GROUP) * scales.unsqueeze(2)
    return w.view(out, padded)[:, :inp]


def _deployed_linear(linear: nn.Linear, relu: bool) -> nn.Module:
    if linear.weight.numel() >= INT8_MIN_WEIGHTS:
        return Int8Linear(linear, relu)
    return HalfLinear(linear, relu)


def fold_batchnorm(conv: nn.Conv1d, bn: nn.BatchNorm1d):
    """(weight, bias) of conv followed by bn in eval mode, as one convolution."""
    scale = bn.weight.detach() / torch.sqrt(bn.running_var.detach() + bn.eps)
    weight = conv.weight.detach() * scale.view(-1, 1, 1)
    bias = bn.bias.detach() - bn.running_mean.detach() * scale
    if conv.bias is not None:
        bias = bias + conv.bias.detach() * scale
    return weight.contiguous().float(), bias.contiguous().float()


class FusedLidarResNet(nn.Module):
    """nets.LidarResNet (eval mode) on the fused kernels: same input (ranges in network
    units, [B, beams]) and output ([B, 2560] for 1080 beams)."""

    def __init__(self, lidar: nets.LidarResNet):
        super().__init__()
        if lidar.conv.kernel_size != (7,) or lidar.conv.stride != (3,) or lidar.conv.padding != (3,):
            raise ValueError("FusedLidarResNet: the stem must be conv 7, stride 3, padding 3")
        self.out_dim = lidar.out_dim
        w, b = fold_batchnorm(lidar.conv, lidar.bn)
        self.register_buffer("stem_weight", w)
        self.register_buffer("stem_bias", b)
        # the residual blocks' kernel-3 convolutions run as Winograd F(4, 3): their filters
        # are kept transformed ([6, c_out, c_in], twice the floats, half the multiply-adds)
        for prefix, conv, bn in [("b1c1", lidar.block1.conv1, lidar.block1.bn1),
                                 ("b1c2", lidar.block1.conv2, lidar.block1.bn2),
                                 ("b2c1", lidar.block2.conv1, lidar.block2.bn1),
                                 ("b2c2", lidar.block2.conv2, lidar.block2.bn2)]:
            w, b = fold_batchnorm(conv, bn)
            self.register_buffer(prefix + "_u", torch.ops.dln.winograd_f43_weights(w))
            self.register_buffer(prefix + "_bias", b)

    def forward(self, r: torch.Tensor) -> torch.Tensor:
        x = torch.ops.dln.stem_conv_maxpool(r, self.stem_weight, self.stem_bias)
        y = torch.ops.dln.conv1d_k3_f43(x, self.b1c1_u, self.b1c1_bias, None, True)
        x = torch.ops.dln.conv1d_k3_f43(y, self.b1c2_u, self.b1c2_bias, x, True)
        y = torch.ops.dln.conv1d_k3_f43(x, self.b2c1_u, self.b2c1_bias, None, True)
        x = torch.ops.dln.conv1d_k3_f43(y, self.b2c2_u, self.b2c2_bias, x, True)
        return torch.ops.dln.avg_pool3_flatten(x)


def _convert_sequential(seq: nn.Sequential) -> nn.Sequential:
    items = list(seq)
    layers = []
    i = 0
    while i < len(items):
        m = items[i]
        if isinstance(m, nn.Linear):
            relu = i + 1 < len(items) and isinstance(items[i + 1], nn.ReLU)
            layers.append(_deployed_linear(m, relu))
            i += 2 if relu else 1
            continue
        layers.append(_convert_sequential(m) if isinstance(m, nn.Sequential) else _convert(m))
        i += 1
    return nn.Sequential(*layers)


def _convert(module: nn.Module) -> nn.Module:
    if isinstance(module, nets.LidarResNet):
        return FusedLidarResNet(module)
    if isinstance(module, nn.Sequential):
        return _convert_sequential(module)
    if isinstance(module, nn.Linear):
        return _deployed_linear(module, relu=False)
    for name, child in list(module.named_children()):
        setattr(module, name, _convert(child))
    return module


def _layers(module: nn.Module) -> List[Tuple[nn.Module, bool]]:
    """(layer, its fused ReLU) for the deployed Linear layers of a (nested) Sequential, in call order."""
    if isinstance(module, (HalfLinear, Int8Linear)):
        return [(module, module.relu)]
    if isinstance(module, nn.Sequential):
        return [layer for child in module for layer in _layers(child)]
    raise TypeError(f"cannot fuse a {type(module).__name__}: expected deployed Linear layers")


class _Chains:
    """The operator arguments for chains of deployed layers, each chain a list of (layer,
    relu after it): per layer its weight, scales (an empty tensor for float16) and bias;
    (in, relu); and the layers per chain."""

    def __init__(self, chains: List[List[Tuple[nn.Module, bool]]]):
        self.tensors: List[torch.Tensor] = []
        self.layers: List[int] = []
        self.lengths: List[int] = []
        no_scales = torch.zeros(0)
        for chain in chains:
            self.lengths.append(len(chain))
            for layer, relu in chain:
                if isinstance(layer, Int8Linear):
                    self.tensors += [layer.weight, layer.scales, layer.bias]
                    self.layers += [layer.in_features, int(relu)]
                else:
                    self.tensors += [layer.weight, no_scales, layer.bias]
                    self.layers += [layer.weight.shape[1], int(relu)]


def _attention_chain(attention: nn.Module) -> List[Tuple[nn.Module, bool]]:
    # nets.Attention applies its ReLU after w1 itself (w1 is converted without one), then
    # w2, then the softmax (which the operator does)
    return [(attention.w1, True), (attention.w2, False)]


def _lidar_tensors(lidar: FusedLidarResNet) -> List[torch.Tensor]:
    return [lidar.stem_weight, lidar.stem_bias, lidar.b1c1_u, lidar.b1c1_bias, lidar.b1c2_u, lidar.b1c2_bias,
            lidar.b2c1_u, lidar.b2c1_bias, lidar.b2c2_u, lidar.b2c2_bias]


class FusedProposedPolicy(nn.Module):
    """A deployed nets.ProposedPolicy run by one operator (dln::proposed_forward): same
    inputs and outputs (cmd, L, a, b). The operator's lists hold the children's own
    buffers (not copies), so loading a state dict into this module updates them."""

    def __init__(self, policy: nets.ProposedPolicy):
        super().__init__()
        self.planner = policy.planner
        self.controller = policy.controller
        p, c = self.planner, self.controller
        chains = _Chains([_layers(p.f_r), _layers(p.f_g), _layers(p.f_h.rows), _layers(p.f_h.fc), _layers(p.f_o),
                          _attention_chain(p.attention), _layers(p.head), _layers(c.f_l),
                          _attention_chain(c.attention), _layers(c.head)])
        self.lidar_weights: List[torch.Tensor] = _lidar_tensors(p.lidar)
        self.linear_weights: List[torch.Tensor] = chains.tensors
        self.layer_spec: List[int] = chains.layers
        self.chain_lengths: List[int] = chains.lengths

    def forward(self, ranges: torch.Tensor, plan: torch.Tensor, odom: torch.Tensor, people: torch.Tensor,
                people_mask: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        p, c = self.planner, self.controller
        return torch.ops.dln.proposed_forward(
            ranges, plan, odom, people, people_mask, self.lidar_weights, self.linear_weights, self.layer_spec,
            self.chain_lengths, [p.scales.lidar, p.scales.position, p.scales.odom, c.scales.cmd, p.plan_scale,
                                 c.plan_scale])


class _FusedConcatController(nn.Module):
    """A deployed GC or TC run by one operator (dln::concat_controller_forward)."""

    def __init__(self, model: nn.Module):
        super().__init__()
        self.scales = model.scales
        self.lidar = model.lidar
        self.head = model.head
        chains = _Chains([_layers(model.head)])
        self.lidar_weights: List[torch.Tensor] = _lidar_tensors(model.lidar)
        self.linear_weights: List[torch.Tensor] = chains.tensors
        self.layer_spec: List[int] = chains.layers


class FusedGoalController(_FusedConcatController):
    def forward(self, ranges: torch.Tensor, subgoal: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        return torch.ops.dln.concat_controller_forward(ranges, subgoal, self.lidar_weights, self.linear_weights,
                                                       self.layer_spec,
                                                       [self.scales.lidar, self.scales.subgoal, self.scales.cmd])


class FusedTrajectoryController(_FusedConcatController):
    def forward(self, ranges: torch.Tensor, plan: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        return torch.ops.dln.concat_controller_forward(ranges, plan, self.lidar_weights, self.linear_weights,
                                                       self.layer_spec,
                                                       [self.scales.lidar, self.scales.position, self.scales.cmd])


FUSED = {nets.ProposedPolicy: FusedProposedPolicy, nets.GoalController: FusedGoalController,
         nets.TrajectoryController: FusedTrajectoryController}


def _fuse(model: nn.Module) -> nn.Module:
    fused = FUSED.get(type(model))
    return fused(model) if fused else model   # a part (a LocalPlanner alone, ...): layer by layer


def deployable(model: nn.Module, fused: bool = True) -> nn.Module:
    """A deployed copy of a trained model (the model itself is left as it is). fused: the
    whole policy as one operator (the shipped form); else layer by layer."""
    load_ops()
    converted = _convert(copy.deepcopy(model).eval()).eval()
    return _fuse(converted).eval() if fused else converted


def is_deployed(module) -> bool:
    """True for a (scripted or eager) model that holds float16 or int8 linear weights."""
    return any(b.dtype in (torch.float16, torch.int8) for b in module.buffers())


# -- the stock form: the deployed network in plain float32 torch ---------------------------

def _winograd_inverse() -> torch.Tensor:
    """[3, 6]: the left inverse of the F(4, 3) filter transform (u = G g), from the kernel's
    own transform of the three unit filters."""
    basis = torch.eye(3, dtype=torch.float32).view(3, 1, 1, 3)
    g = torch.stack([torch.ops.dln.winograd_f43_weights(b)[:, 0, 0] for b in basis], dim=1)   # [6, 3]
    return torch.linalg.pinv(g.double())


def _identity_batchnorm(bn: nn.BatchNorm1d, bias: torch.Tensor):
    """bn in eval mode adds `bias` and nothing else (a BatchNorm folded into the convolution)."""
    bn.weight.data.fill_(1.0)
    bn.bias.data.copy_(bias)
    bn.running_mean.data.zero_()
    bn.running_var.data.fill_(1.0 - bn.eps)


def _restore_lidar(orig: nets.LidarResNet, fused: FusedLidarResNet, inverse: torch.Tensor):
    orig.conv.weight.data.copy_(fused.stem_weight)
    _identity_batchnorm(orig.bn, fused.stem_bias)
    for prefix, conv, bn in [("b1c1", orig.block1.conv1, orig.block1.bn1), ("b1c2", orig.block1.conv2, orig.block1.bn2),
                             ("b2c1", orig.block2.conv1, orig.block2.bn1), ("b2c2", orig.block2.conv2, orig.block2.bn2)]:
        u = getattr(fused, prefix + "_u").double()                         # [6, c_out, c_in]
        conv.weight.data.copy_(torch.einsum("kt,toi->oik", inverse, u).float())
        _identity_batchnorm(bn, getattr(fused, prefix + "_bias"))


def _restore_linear(orig: nn.Linear, layer: nn.Module):
    if isinstance(layer, Int8Linear):
        weight = dequantize_int8(layer.weight, layer.scales, layer.in_features)
    elif isinstance(layer, HalfLinear):
        weight = layer.weight.float()
    else:
        raise TypeError(f"expected a deployed Linear, got {type(layer).__name__}")
    orig.weight.data.copy_(weight)
    if orig.bias is not None:
        orig.bias.data.copy_(layer.bias)


def _restore(orig: nn.Module, conv: nn.Module, inverse: torch.Tensor):
    """Writes the deployed weights of `conv` (the layer-by-layer form) into `orig`, the float32
    module it was converted from: the mirror of _convert."""
    if isinstance(orig, nets.LidarResNet):
        return _restore_lidar(orig, conv, inverse)
    if isinstance(orig, nn.Linear):
        return _restore_linear(orig, conv)
    if isinstance(orig, nn.Sequential):
        items, j = list(orig), 0
        i = 0
        while i < len(items):
            m = items[i]
            if isinstance(m, nn.Linear):
                _restore_linear(m, conv[j])
                i += 2 if i + 1 < len(items) and isinstance(items[i + 1], nn.ReLU) else 1
            else:
                _restore(m, conv[j], inverse)
                i += 1
            j += 1
        return None
    for name, child in orig.named_children():
        _restore(child, getattr(conv, name), inverse)
    return None


def stock_from_deployed(deployed_state: dict, fresh: nn.Module) -> nn.Module:
    """The float32 module (`fresh`: an untrained dln.learning.nets model of the same method
    and features) computing what a deployed model with `deployed_state` computes: int8 weights
    dequantized, float16 ones widened, BatchNorms kept folded (as an added bias), Winograd
    filters transformed back. It runs on stock torch (no torch.ops.dln); its outputs differ
    from the deployed operators' only by their int16 activations and summation order."""
    load_ops()
    fresh = fresh.eval()
    conv = deployable(fresh, fused=False)
    conv.load_state_dict(deployed_state)
    stock = copy.deepcopy(fresh)
    # buffers and parameters of unconverted modules (input scales, plan scales) by name
    own = stock.state_dict()
    for key, value in conv.state_dict().items():
        if key in own and own[key].dtype == value.dtype and own[key].shape == value.shape:
            own[key].copy_(value)
    _restore(stock, conv, _winograd_inverse())
    return stock.eval()
