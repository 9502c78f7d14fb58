"""Checkpoints: round trips give identical rewards/policies; mismatches fail clearly."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import torch

from irl import TODIRL, BehaviourCloning, MaxEntIRL
from irl.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from irl.models import LayoutError

from ._grid import task_product
from ._tiny import chain


@pytest.fixture(scope="module")
def prod_and_counts():
    prod = task_product(4, gamma=0.9)
    rng = np.random.default_rng(0)
    counts = rng.integers(0, 4, size=(prod.num_states, prod.num_actions)).astype(float)
    counts[prod.absorbing] = 0
    return prod, counts


@pytest.mark.parametrize("cls", [TODIRL, MaxEntIRL], ids=["todirl", "maxent"])
def test_round_trip_gives_identical_rewards_and_policies(tmp_path, prod_and_counts, cls):
    prod, counts = prod_and_counts
    model = cls(gamma=0.9, seed=3, lr=0.02, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=3)
    path = model.save(tmp_path / "model.pt")
    loaded = cls.load(path)
    np.testing.assert_array_equal(loaded.reward(prod), model.reward(prod))
    np.testing.assert_allclose(loaded.policy(prod), model.policy(prod), atol=1e-9)
    assert loaded.gamma == 0.9 and loaded.layout == model.layout
    assert loaded.options == model.options
    assert [p.name for p in tmp_path.iterdir()] == ["model.pt"]  # no temporary left behind


def test_bc_round_trip(tmp_path, prod_and_counts):
    prod, counts = prod_and_counts
    bc = BehaviourCloning(seed=0, eval_every=0, progress=False)
    bc.fit(prod, counts, epochs=2)
    loaded = BehaviourCloning.load(bc.save(tmp_path / "bc.pt"))
    np.testing.assert_array_equal(loaded.policy(prod), bc.policy(prod))


def test_loading_another_kind_or_a_damaged_file_fails(tmp_path, prod_and_counts):
    prod, counts = prod_and_counts
    model = TODIRL(gamma=0.9, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=1)
    path = model.save(tmp_path / "t.pt")
    with pytest.raises(CheckpointError, match="a TODIRL checkpoint, not a MaxEntIRL one"):
        MaxEntIRL.load(path)
    with pytest.raises(CheckpointError, match="no such checkpoint file"):
        TODIRL.load(tmp_path / "missing.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint at all")
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        TODIRL.load(junk)
    other = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(3)}, other)
    with pytest.raises(CheckpointError, match="not a todirl checkpoint"):
        TODIRL.load(other)


def test_weights_that_do_not_fit_the_network_fail(tmp_path, prod_and_counts):
    prod, counts = prod_and_counts
    model = TODIRL("seed", gamma=0.9, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=1)
    config, state = load_checkpoint(model.save(tmp_path / "a.pt"), kind="TODIRL")
    config["model"]["args"]["hidden"] = [7, 7]
    save_checkpoint(tmp_path / "b.pt", kind="TODIRL", config=config, state_dict=state)
    with pytest.raises(CheckpointError, match="weights do not fit RewardMLP"):
        TODIRL.load(tmp_path / "b.pt")


def test_a_loaded_model_refuses_a_product_of_another_layout(tmp_path, prod_and_counts):
    prod, counts = prod_and_counts
    model = TODIRL(gamma=0.9, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=1)
    loaded = TODIRL.load(model.save(tmp_path / "m.pt"))
    with pytest.raises(LayoutError, match="features have dimension 3"):
        loaded.policy(chain(4))


def test_a_custom_reward_model_needs_its_module_to_load(tmp_path, prod_and_counts):
    prod, counts = prod_and_counts
    net = torch.nn.Linear(45 + 4 + 4, 1).double()
    model = TODIRL(reward_model=net, gamma=0.9, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=1)
    path = model.save(tmp_path / "c.pt")
    with pytest.raises(CheckpointError, match="pass reward_model="):
        TODIRL.load(path)
    fresh = torch.nn.Linear(53, 1).double()
    loaded = TODIRL.load(path, reward_model=fresh)
    np.testing.assert_array_equal(loaded.reward(prod), model.reward(prod))


class ScaledLinear(torch.nn.Module):
    """A custom reward model that says how to rebuild itself (``checkpoint_args``)."""

    def __init__(self, width: int, scale: float) -> None:
        super().__init__()
        self.width, self.scale = width, scale
        self.linear = torch.nn.Linear(width, 1, dtype=torch.float64)

    def checkpoint_args(self) -> dict:
        return {"width": self.width, "scale": self.scale}

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.scale * self.linear(x).squeeze(-1)


def test_a_custom_reward_model_loads_from_the_classes_the_caller_allows(tmp_path, prod_and_counts):
    prod, counts = prod_and_counts
    model = TODIRL(reward_model=ScaledLinear(53, 2.5), gamma=0.9, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=2)
    path = model.save(tmp_path / "s.pt")
    with pytest.raises(CheckpointError, match=r"ScaledLinear, which is not among the classes"):
        TODIRL.load(path)  # the file names the class; it is never imported from there
    loaded = TODIRL.load(path, model_classes=[torch.nn.Linear, ScaledLinear])
    assert isinstance(loaded.model, ScaledLinear) and loaded.model.scale == 2.5
    np.testing.assert_array_equal(loaded.reward(prod), model.reward(prod))
    config, _ = load_checkpoint(path, kind=TODIRL.kind)
    config["model"]["qualname"] = "NoSuchModel"
    save_checkpoint(
        tmp_path / "bad.pt", kind=TODIRL.kind, config=config, state_dict=loaded.model.state_dict()
    )
    with pytest.raises(CheckpointError, match="NoSuchModel, which is not among the classes"):
        TODIRL.load(tmp_path / "bad.pt", model_classes=[ScaledLinear])


def test_a_failed_write_leaves_the_old_file(tmp_path, prod_and_counts, monkeypatch):
    prod, counts = prod_and_counts
    model = TODIRL(gamma=0.9, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=1)
    path = model.save(tmp_path / "m.pt")
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(torch, "save", boom)
    with pytest.raises(OSError, match="disk full"):
        model.save(path, overwrite=True)
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["m.pt"]


def test_a_checkpoint_from_before_model_dtype_loads_its_float64_network(tmp_path, prod_and_counts):
    # checkpoints written before the network got its own dtype held a float64 network
    prod, counts = prod_and_counts
    model = TODIRL(gamma=0.9, eval_every=0, progress=False, model_dtype="float64")
    model.fit(prod, counts, iterations=2)
    config, state = load_checkpoint(model.save(tmp_path / "new.pt"), kind="TODIRL")
    del config["options"]["model_dtype"]
    old = save_checkpoint(tmp_path / "old.pt", kind="TODIRL", config=config, state_dict=state)
    loaded = TODIRL.load(old)
    assert loaded.options.model_dtype == "float64"
    assert next(loaded.model.parameters()).dtype == torch.float64
    np.testing.assert_array_equal(loaded.reward(prod), model.reward(prod))


# ------------------------------------------------------------ hostile files


@pytest.fixture(scope="module")
def fitted(prod_and_counts):
    prod, counts = prod_and_counts
    model = TODIRL("seed", gamma=0.9, seed=1, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=2)
    return model


def _rewrite(tmp_path, source, name, edit):
    """A checkpoint whose configuration and weights ``edit(config, state)`` changed,
    saved with a valid checksum (so only the loader's own checks can refuse it)."""
    config, state = load_checkpoint(source, kind="TODIRL")
    edit(config, state)
    return save_checkpoint(tmp_path / name, kind="TODIRL", config=config, state_dict=state)


def test_a_checkpoint_never_imports_a_module_its_file_names(tmp_path, fitted, monkeypatch):
    marker = tmp_path / "imported"
    (tmp_path / "planted.py").write_text(
        f"open({str(marker)!r}, 'w').close()\n"
        "import torch\nclass Model(torch.nn.Linear):\n    pass\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    source = fitted.save(tmp_path / "m.pt")

    def plant(config, state):
        config["model"] = {"class": "custom", "module": "planted", "qualname": "Model", "args": {}}

    path = _rewrite(tmp_path, source, "planted.pt", plant)
    with pytest.raises(CheckpointError, match="never imports a module"):
        TODIRL.load(path)
    with pytest.raises(CheckpointError, match="never imports a module"):
        TODIRL.load(path, model_classes=[ScaledLinear])
    assert not marker.exists()


def test_sizes_in_the_file_cannot_ask_for_more_than_its_weights(tmp_path, fitted):
    source = fitted.save(tmp_path / "m.pt")

    def huge(config, state):  # 10^7 × 10^7 float32 weights: 400 TB
        config["model"]["args"]["hidden"] = [10**7, 10**7]

    def other(config, state):  # small, but not these weights
        config["model"]["args"]["hidden"] = [3, 3]

    with pytest.raises(CheckpointError, match=r"size 10000000, more than the \d+ weight entries"):
        TODIRL.load(_rewrite(tmp_path, source, "huge.pt", huge))
    with pytest.raises(CheckpointError, match=r"weights do not fit RewardMLP: .*first differences"):
        TODIRL.load(_rewrite(tmp_path, source, "other.pt", other))


def test_non_finite_weights_are_refused(tmp_path, fitted):
    source = fitted.save(tmp_path / "m.pt")

    def poison(config, state):
        state["net.0.weight"][0, 0] = float("nan")

    with pytest.raises(CheckpointError, match=r"weight 'net.0.weight' holds NaN or infinite"):
        TODIRL.load(_rewrite(tmp_path, source, "nan.pt", poison))


def test_a_device_in_the_file_is_checked(tmp_path, fitted):
    source = fitted.save(tmp_path / "m.pt")

    def on(device):
        def edit(config, state):
            config["options"]["device"] = device

        return edit

    with pytest.raises(CheckpointError, match="'warp:0' is not a torch device"):
        TODIRL.load(_rewrite(tmp_path, source, "warp.pt", on("warp:0")))
    cuda = _rewrite(tmp_path, source, "cuda.pt", on("cuda"))
    if not torch.cuda.is_available():
        with pytest.raises(CheckpointError, match=r"CUDA is not available.*device='cpu'"):
            TODIRL.load(cuda)
    assert TODIRL.load(cuda, device="cpu").device == torch.device("cpu")


def test_an_edited_or_bit_flipped_checkpoint_is_refused(tmp_path, prod_and_counts, fitted):
    prod, _ = prod_and_counts
    path = fitted.save(tmp_path / "m.pt")
    payload = torch.load(path, weights_only=True)
    payload["state_dict"]["net.0.bias"][0] += 1e-3  # an edit that keeps the old digest
    torch.save(payload, tmp_path / "edited.pt")
    with pytest.raises(CheckpointError, match="checksum does not match"):
        TODIRL.load(tmp_path / "edited.pt")

    data = path.read_bytes()
    reward = fitted.reward(prod)
    rng = np.random.default_rng(14)
    refused = 0
    for bit in rng.choice(len(data) * 8, size=40, replace=False):
        damaged = bytearray(data)
        damaged[bit // 8] ^= 1 << (bit % 8)
        flipped = tmp_path / "flipped.pt"
        flipped.write_bytes(bytes(damaged))
        try:
            loaded = TODIRL.load(flipped)
        except CheckpointError:
            refused += 1
        else:  # a flip in a field the zip reader ignores: the weights are intact
            np.testing.assert_array_equal(loaded.reward(prod), reward, err_msg=f"bit {bit}")
    assert refused >= 30


def test_a_version_1_checkpoint_without_checksum_loads_with_a_warning(tmp_path, prod_and_counts):
    prod, counts = prod_and_counts
    model = TODIRL("seed", gamma=0.9, eval_every=0, progress=False)
    model.fit(prod, counts, iterations=1)
    payload = torch.load(model.save(tmp_path / "m.pt"), weights_only=True)
    config = json.loads(payload["config"])
    args = config["model"].pop("args")  # version 1 wrote the RewardMLP's shape inline
    config["model"].update(args)
    payload.update(version=1, config=json.dumps(config))
    del payload["sha256"]
    torch.save(payload, tmp_path / "v1.pt")
    with pytest.warns(UserWarning, match="no checksum"):
        loaded = TODIRL.load(tmp_path / "v1.pt")
    np.testing.assert_array_equal(loaded.reward(prod), model.reward(prod))


def test_save_refuses_to_overwrite_unless_asked(tmp_path, fitted):
    path = fitted.save(tmp_path / "m.pt")
    with pytest.raises(FileExistsError, match="overwrite=True"):
        fitted.save(path)
    fitted.save(path, overwrite=True)
    assert sorted(os.listdir(tmp_path)) == ["m.pt"]


def test_save_removes_what_interrupted_saves_of_its_target_left(tmp_path, fitted):
    import fcntl

    stale = tmp_path / ".m.pt.ab1_cd2e.tmp"  # atomic_writer's name for a temporary of m.pt
    busy = tmp_path / ".m.pt.zz9zz9zz.tmp"  # another save is writing it right now
    foreign = [tmp_path / ".n.pt.ab1_cd2e.tmp", tmp_path / ".m.pt.notours", tmp_path / "x.tmp"]
    for p in (stale, busy, *foreign):
        p.write_bytes(b"partial")
    with open(busy, "rb") as held:
        fcntl.flock(held.fileno(), fcntl.LOCK_EX)
        fitted.save(tmp_path / "m.pt")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["m.pt", busy.name, *(p.name for p in foreign)]
    )


@pytest.mark.slow
def test_a_save_killed_midway_is_cleaned_up_by_the_next(tmp_path, fitted):
    import signal
    import subprocess
    import sys
    from pathlib import Path

    script = (
        "import sys, time, torch\n"
        "from irl.checkpoint import save_checkpoint\n"
        "def stuck(obj, handle):\n"
        "    handle.write(b'half a checkpoint'); handle.flush()\n"
        "    print('writing', flush=True); time.sleep(60)\n"
        "torch.save = stuck\n"
        "save_checkpoint(sys.argv[1], kind='TODIRL', config={}, state_dict={})\n"
    )
    target = tmp_path / "m.pt"
    child = subprocess.Popen(
        [sys.executable, "-c", script, str(target)],
        stdout=subprocess.PIPE,
        text=True,
        cwd=Path(__file__).resolve().parents[2],  # the repository root: irl importable
    )
    try:
        assert child.stdout.readline().strip() == "writing"
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    leftovers = [p.name for p in tmp_path.iterdir()]
    assert len(leftovers) == 1 and leftovers[0].startswith(".m.pt.")  # what kill -9 leaves
    fitted.save(target)  # the child's lock went with it: its temporary is stale
    assert [p.name for p in tmp_path.iterdir()] == ["m.pt"]


def test_a_count_of_heads_in_the_file_cannot_make_the_build_run_long(
    tmp_path, prod_and_counts, monkeypatch
):
    prod, counts = prod_and_counts
    model = TODIRL("stagewise", gamma=0.9, eval_every=0, progress=False, hidden=(4,))
    model.fit(prod, counts, iterations=1)

    def many_heads(config, state):  # the layout agrees, so no width check can refuse it
        config["model"]["args"]["num_dfa_states"] = 10**5
        config["layout"]["num_dfa_states"] = 10**5

    path = _rewrite(tmp_path, model.save(tmp_path / "s.pt"), "heads.pt", many_heads)
    built = 0
    module_init = torch.nn.Module.__init__

    def counting_init(self, *args, **kwargs):
        nonlocal built
        built += 1
        module_init(self, *args, **kwargs)

    monkeypatch.setattr(torch.nn.Module, "__init__", counting_init)
    with pytest.raises(CheckpointError, match=r"registers more than \d+ modules.*16 weight"):
        TODIRL.load(path)
    # refused within its budget: far fewer modules than the 10^5 heads the file asks for
    assert built < 1_000, built
