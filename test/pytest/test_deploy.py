"""dln/learning/deploy.py and the torch.ops.dln kernels (src/policy_kernels) on real samples.

The kernels must compute exactly what torch's float32 operators compute on the same
(float16- or int8-rounded) weights, on the robot's batch-1 path and batched; the deployed model must
stay within the export's tolerance of the trained one and keep its masking; the
shipped policies must be deployed; a missing kernel library must be one clear line.
"""
import os
import subprocess
import sys

import pytest
import torch
from torch.nn import functional as TF

from dln.learning import deploy
from dln.learning import features as F
from dln.learning import nets
from dln.learning import policy as P

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
SPEC = F.FeatureSpec()


@pytest.fixture(scope="module", autouse=True)
def ops():
    return deploy.load_ops()


def _trained_like(model):
    """Random weights with non-trivial BatchNorm statistics (a fresh model's are 0 and 1,
    which would hide a wrong fold)."""
    torch.manual_seed(1)
    for m in model.modules():
        if isinstance(m, torch.nn.BatchNorm1d):
            m.running_mean.uniform_(-0.5, 0.5)
            m.running_var.uniform_(0.5, 2.0)
            m.weight.data.uniform_(0.5, 1.5)
            m.bias.data.uniform_(-0.2, 0.2)
    return model.eval()


def test_linear_kernel_equals_torch_on_the_rounded_weights():
    torch.manual_seed(0)
    for rows in (1, 3, 6):
        for inp, out in ((20, 32), (2560, 512), (37, 5)):
            x = torch.randn(rows, inp)
            w = (torch.randn(out, inp) * 0.05).half()
            b = torch.randn(out)
            for relu in (False, True):
                ref = TF.linear(x, w.float(), b)
                ref = torch.relu(ref) if relu else ref
                got = torch.ops.dln.linear_f16(x, w, b, relu)
                assert got.shape == ref.shape and torch.allclose(got, ref, atol=1e-5, rtol=0), (rows, inp, relu)
    # leading dimensions are kept ([B, P, in] -> [B, P, out]: the batched PointNet)
    x3 = torch.randn(2, 4, 20)
    w3 = torch.randn(5, 20).half()
    assert torch.allclose(torch.ops.dln.linear_f16(x3, w3, torch.zeros(5), False), TF.linear(x3, w3.float()),
                          atol=1e-5, rtol=0)
    with pytest.raises(RuntimeError, match="float16"):
        torch.ops.dln.linear_f16(torch.randn(1, 4), torch.randn(3, 4), torch.zeros(3), False)
    with pytest.raises(RuntimeError, match="differs from weight"):
        torch.ops.dln.linear_f16(torch.randn(1, 5), torch.randn(3, 4).half(), torch.zeros(3), False)


def _round_rows_int16(x):
    """The activation rounding of dln::linear_q8: each row to int16 with scale max|x| / 32767."""
    amax = x.abs().amax(dim=-1, keepdim=True)
    inv = torch.where(amax > 0, 32767.0 / amax, torch.zeros_like(amax))
    return torch.round(x * inv) * (amax / 32767.0)


def test_int8_kernel_equals_torch_on_the_rounded_weights_and_activations():
    torch.manual_seed(0)
    for rows in (1, 3):
        for inp, out in ((2563, 64), (1024, 512), (100, 7)):
            lin = torch.nn.Linear(inp, out)
            q, scales = deploy.quantize_int8(lin.weight.detach())
            assert q.dtype == torch.int8 and q.shape == (out, -(-inp // 64) * 64)
            assert scales.shape == (out, q.shape[1] // 64)
            w = deploy.dequantize_int8(q, scales, inp)
            # quantisation: at most half a step per weight, the step being its group's max / 127
            step = scales.repeat_interleave(64, dim=1)[:, :inp]
            assert ((w - lin.weight.detach()).abs() <= 0.5 * step + 1e-7).all()
            x = torch.randn(rows, inp)
            b = lin.bias.detach()
            for relu in (False, True):
                ref = TF.linear(_round_rows_int16(x), w, b)
                ref = torch.relu(ref) if relu else ref
                got = torch.ops.dln.linear_q8(x, q, scales, b, relu)
                assert got.shape == ref.shape and torch.allclose(got, ref, atol=1e-5, rtol=0), (rows, inp, relu)
    x3 = torch.randn(2, 4, 100)
    assert torch.allclose(torch.ops.dln.linear_q8(x3, q, scales, b, False), TF.linear(_round_rows_int16(x3), w, b),
                          atol=1e-5, rtol=0)
    with pytest.raises(RuntimeError, match="int8"):
        torch.ops.dln.linear_q8(torch.randn(1, 100), w, scales, b, False)
    with pytest.raises(RuntimeError, match="padded to 64"):
        torch.ops.dln.linear_q8(torch.randn(1, 200), q, scales, b, False)
    with pytest.raises(RuntimeError, match="scales must be"):
        torch.ops.dln.linear_q8(torch.randn(1, 100), q, scales[:, :1], b, False)


def test_large_layers_are_int8_and_small_ones_float16():
    model = _trained_like(nets.ProposedPolicy(nets.LocalPlanner(SPEC), nets.VelocityController(SPEC)))
    dep = deploy.deployable(model)
    # the conversion keeps the module order (a Linear and its ReLU become one layer)
    trained = [m for m in model.modules() if isinstance(m, torch.nn.Linear)]
    deployed = [m for m in dep.modules() if isinstance(m, (deploy.Int8Linear, deploy.HalfLinear))]
    assert len(trained) == len(deployed) > 0
    large = 0
    for i, (lin, layer) in enumerate(zip(trained, deployed)):
        assert torch.equal(layer.bias, lin.bias.detach()), i
        if lin.weight.numel() >= deploy.INT8_MIN_WEIGHTS:
            large += 1
            assert isinstance(layer, deploy.Int8Linear), i
        else:
            assert isinstance(layer, deploy.HalfLinear), i
    assert large == 4   # f_r, f_h's fc, the planner head's first layer, the controller head's


def test_lidar_kernels_equal_the_eval_mode_resnet(samples):
    lidar = _trained_like(nets.LidarResNet(SPEC.beams))
    fused = deploy.FusedLidarResNet(lidar)
    r = torch.from_numpy(samples["ranges"]) / SPEC.lidar_clip
    with torch.no_grad():
        ref = lidar(r)
        assert torch.allclose(fused(r), ref, atol=1e-5, rtol=0)
        for i in (0, 17):
            assert torch.allclose(fused(r[i:i + 1]), ref[i:i + 1], atol=1e-5, rtol=0)
    # each kernel on its own against torch's operators
    x = torch.randn(2, 64, 120)
    w, b = torch.randn(64, 64, 3) * 0.1, torch.randn(64)
    ref = torch.relu(TF.conv1d(x, w, b, padding=1) + x)
    assert torch.allclose(torch.ops.dln.conv1d_k3(x, w, b, x, True), ref, atol=1e-5, rtol=0)
    assert torch.allclose(torch.ops.dln.conv1d_k3(x, w, b, None, False), TF.conv1d(x, w, b, padding=1),
                          atol=1e-5, rtol=0)
    w7, b7 = torch.randn(64, 1, 7), torch.randn(64)
    ref = TF.max_pool1d(torch.relu(TF.conv1d(r[:3].unsqueeze(1), w7, b7, stride=3, padding=3)), 3, 3)
    assert torch.allclose(torch.ops.dln.stem_conv_maxpool(r[:3].contiguous(), w7, b7), ref, atol=1e-5, rtol=0)
    assert torch.allclose(torch.ops.dln.avg_pool3_flatten(x), torch.flatten(TF.avg_pool1d(x, 3, 3), 1),
                          atol=1e-6, rtol=0)
    with pytest.raises(RuntimeError, match="residual"):
        torch.ops.dln.conv1d_k3(x, w, b, torch.zeros(2, 64, 7), True)
    u = torch.ops.dln.winograd_f43_weights(w)
    assert u.shape == (6, 64, 64)
    assert torch.allclose(torch.ops.dln.conv1d_k3_f43(x, u, b, x, True), torch.relu(TF.conv1d(x, w, b, padding=1) + x),
                          atol=1e-5, rtol=0)
    assert torch.allclose(torch.ops.dln.conv1d_k3_f43(x, u, b, None, False), TF.conv1d(x, w, b, padding=1),
                          atol=1e-5, rtol=0)
    with pytest.raises(RuntimeError, match="u must be"):
        torch.ops.dln.conv1d_k3_f43(x, w, b, None, False)


def test_deployed_policy_stays_close_and_keeps_the_mask(samples):
    model = _trained_like(nets.ProposedPolicy(nets.LocalPlanner(SPEC), nets.VelocityController(SPEC)))
    dep = deploy.deployable(model)
    assert deploy.is_deployed(dep) and not deploy.is_deployed(model)
    assert all(b.dtype in (torch.float16, torch.int8) for n, b in dep.named_buffers() if n.endswith(".weight")
               and "lidar" not in n)
    args = P.input_tensors("proposed", samples)
    with torch.no_grad():
        ref, got = model(*args), dep(*args)
        assert P.max_abs_diff(ref, got) <= P.DEPLOYED_TOLERANCE
        assert P.max_abs_diff(ref, got) > 0          # the weights really are rounded
        # batch 1 (the robot's path) gives the batch's rows
        for i in range(0, len(args[0]), 9):
            one = dep(*(a[i:i + 1] for a in args))
            assert P.max_abs_diff([x[i:i + 1] for x in got], one) <= 1e-5
        # junk in padded people rows changes nothing
        people, mask = args[3].clone(), args[4]
        people[mask < 0.5] = 7.0
        padded = dep(args[0], args[1], args[2], people, mask)
    for x, y in zip(got, padded):
        assert torch.equal(x, y)
    # scripting keeps it (the ops are TorchScript operators), frozen too
    scripted = torch.jit.freeze(torch.jit.script(dep))
    with torch.no_grad():
        assert P.max_abs_diff(scripted(*args), got) <= 1e-5


def test_shipped_policies_have_both_forms():
    for method in P.METHODS:
        folder = os.path.join(REPO, "models", method)
        module, card = P.load_policy(folder, method=method)
        assert card["loaded"]["form"] == "accelerated" and deploy.is_deployed(module), method
        assert card["accelerated"]["deploy_format"] == deploy.DEPLOY_FORMAT, method
        assert 0 < card["deployed_max_abs_diff"] <= P.DEPLOYED_TOLERANCE, method
        stock, stock_card = P.load_policy(folder, method=method, form="stock")
        assert stock_card["loaded"]["form"] == "stock" and not deploy.is_deployed(stock), method
        assert card["file"] == P.POLICY_FILE and card["accelerated"]["file"] == P.ACCELERATED_FILE
        for name in (P.POLICY_FILE, P.ACCELERATED_FILE):
            assert os.path.getsize(os.path.join(folder, name)) <= 25e6


@pytest.mark.parametrize("method", P.METHODS)
def test_stock_and_accelerated_forms_agree_on_recorded_samples(samples, method):
    """The two shipped forms on the 64 recorded samples: within FORMS_TOLERANCE (1e-3, in the
    outputs' units: m/s, rad/s, m, attention weights) and within the figure their card states."""
    folder = os.path.join(REPO, "models", method)
    stock, card = P.load_policy(folder, method=method, form="stock")
    accelerated, _ = P.load_policy(folder, method=method, form="accelerated")
    args = P.input_tensors(method, samples)
    with torch.no_grad():
        diff = P.max_abs_diff(stock(*args), accelerated(*args))
        one = P.max_abs_diff(stock(*(a[:1] for a in args)), accelerated(*(a[:1] for a in args)))
    assert max(diff, one) <= FORMS_TOLERANCE
    assert diff <= card["forms_max_abs_diff"] * 1.01 + 1e-7


FORMS_TOLERANCE = 1e-3


def test_restock_rebuilds_the_stock_form_from_the_accelerated_weights(tmp_path, samples):
    """policy restock: a lost policy.pt comes back from policy_accelerated.pt's weights and agrees
    with it within FORMS_TOLERANCE; the accelerated file and the card's training and dagger
    blocks stay; a version-1 card or a damaged accelerated file is one line naming the file."""
    import json
    import shutil
    src = os.path.join(REPO, "models", "gc")
    folder = str(tmp_path / "gc")
    shutil.copytree(src, folder)
    before = json.load(open(os.path.join(folder, P.CARD_FILE)))
    os.remove(os.path.join(folder, P.POLICY_FILE))
    card = P.restock(folder, samples)
    assert card["stock"]["source"] == P.STOCK_FROM_ACCELERATED
    assert card["accelerated"]["file_sha256"] == before["accelerated"]["file_sha256"]
    assert P.file_sha256(os.path.join(folder, P.ACCELERATED_FILE)) == before["accelerated"]["file_sha256"]
    assert card["training"] == before["training"] and card.get("dagger") == before.get("dagger")
    stock, loaded = P.load_policy(folder, method="gc", form="stock")
    accelerated, _ = P.load_policy(folder, method="gc", form="accelerated")
    args = P.input_tensors("gc", samples)
    with torch.no_grad():
        diff = P.max_abs_diff(stock(*args), accelerated(*args))
    assert 0 < diff <= FORMS_TOLERANCE and abs(diff - loaded["forms_max_abs_diff"]) <= 1e-6
    with open(os.path.join(folder, P.ACCELERATED_FILE), "ab") as f:
        f.write(b"x")
    with pytest.raises(P.ModelError, match="policy_accelerated.pt: SHA-256 differs"):
        P.restock(folder, samples)
    card["card_version"] = 1
    with open(os.path.join(folder, P.CARD_FILE), "w") as f:
        json.dump(card, f)
    with pytest.raises(P.ModelError, match="card.json: card_version 1: this step takes version 2"):
        P.restock(folder, samples)


def test_stock_file_loads_on_plain_torch_without_the_project(tmp_path):
    """torch.jit.load in a process that has neither dln nor the kernel library, outside the repository."""
    code = ("import torch\n"
            "m = torch.jit.load(%r)\n"
            "out = m(torch.zeros(1, 1080), torch.zeros(1, 10, 2), torch.zeros(1, 2), torch.zeros(1, 10, 10), "
            "torch.zeros(1, 10))\n"
            "print('OK', tuple(out[0].shape), tuple(out[1].shape))\n") % (os.path.join(REPO, "models", "proposed",
                                                                                   P.POLICY_FILE),)
    env = {"PATH": "/usr/bin:/bin", "OPENBLAS_NUM_THREADS": "1"}
    out = subprocess.run(["/usr/bin/python3", "-c", code], env=env, cwd=str(tmp_path), capture_output=True, text=True,
                         timeout=120)
    assert out.stdout.strip() == "OK (1, 2) (1, 5, 4)", out.stdout + out.stderr


def test_missing_kernel_library_falls_back_to_the_stock_form(tmp_path):
    """auto: the stock form, saying why in one line; asking for the accelerated form: one line."""
    env = dict(os.environ, DLN_BUILD_DIR=str(tmp_path))
    code = ("from dln.learning import policy as P\n"
            "_, card = P.load_policy(%r)\n"
            "print('LOADED', P.describe_loaded(card))\n"
            "try:\n    P.load_policy(%r, form='accelerated')\nexcept P.ModelError as e:\n    print('ERR', e)\n") % (
                (os.path.join(REPO, "models", "gc"),) * 2)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    missing = f"{tmp_path}/lib/{deploy.OPS_LIBRARY}: policy kernel library missing (build it with scripts/setup)"
    lines = out.stdout.strip().splitlines()
    assert lines == [f"LOADED stock float32 policy (policy.pt; accelerated operators unavailable: {missing})",
                     f"ERR {missing}"], out.stdout + out.stderr


def test_a_second_kernel_library_is_refused(tmp_path):
    """torch cannot swap operators in a running process: asking for another library after
    one is loaded must say so, not silently keep the first."""
    first = deploy.load_ops()
    assert deploy.load_ops() == first                       # the same one again: fine
    other = tmp_path / deploy.OPS_LIBRARY
    other.write_bytes(b"")
    with pytest.raises(deploy.OpsError, match="already loaded") as e:
        deploy.load_ops(str(other))
    assert str(other) in str(e.value) and first in str(e.value)


@pytest.mark.parametrize("method", P.METHODS)
def test_fused_network_equals_the_layer_by_layer_deployed_model(samples, method):
    """The one-operator form (dln::proposed_forward, dln::concat_controller_forward) runs the
    same kernels as the layer-by-layer deployed model: equal to float rounding, batched and
    at batch 1, and its operator lists are the children's own buffers (a state dict loaded
    into it takes effect)."""
    model = _trained_like(P.build_eager(method, SPEC))
    layered = deploy.deployable(model, fused=False)
    fused = deploy.deployable(model)
    assert type(fused).__name__.startswith("Fused")
    args = P.input_tensors(method, samples)
    with torch.no_grad():
        ref, got = layered(*args), fused(*args)
        assert [x.shape for x in got] == [x.shape for x in ref]
        assert P.max_abs_diff(ref, got) <= 1e-5
        for i in (0, 5, 33):
            one = fused(*(a[i:i + 1] for a in args))
            assert P.max_abs_diff([x[i:i + 1] for x in ref], one) <= 1e-5
        other = deploy.deployable(_trained_like(P.build_eager(method, SPEC)))
        for p in other.buffers():
            if p.is_floating_point():
                p.add_(0.01)   # other weights (the int8 ones stay: their scales change)
        before = other(*args)
        other.load_state_dict(fused.state_dict())
        assert P.max_abs_diff(before, got) > 1e-3
        assert P.max_abs_diff(other(*args), got) == 0.0


def test_fused_operator_names_what_does_not_fit(samples):
    model = deploy.deployable(_trained_like(P.build_eager("proposed", SPEC)))
    args = P.input_tensors("proposed", samples)
    scales = [model.planner.scales.lidar, model.planner.scales.position, model.planner.scales.odom,
              model.controller.scales.cmd, model.planner.plan_scale, model.controller.plan_scale]
    lengths = list(model.chain_lengths)
    lengths[1], lengths[2] = lengths[1] + 1, lengths[2] - 1   # f_g takes a layer of f_h's rows
    with pytest.raises(RuntimeError, match="planner.f_g layer 2"):
        torch.ops.dln.proposed_forward(*args, model.lidar_weights, model.linear_weights, model.layer_spec, lengths,
                                       scales)
    with pytest.raises(RuntimeError, match="scales must hold 14 values"):
        torch.ops.dln.proposed_forward(*args, model.lidar_weights, model.linear_weights, model.layer_spec,
                                       model.chain_lengths, scales[:-1])
    with pytest.raises(RuntimeError, match="plan must be"):
        torch.ops.dln.proposed_forward(args[0], args[1][:, :, :1], *args[2:], model.lidar_weights,
                                       model.linear_weights, model.layer_spec, model.chain_lengths, scales)
