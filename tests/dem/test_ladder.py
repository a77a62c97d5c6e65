"""The pressure ladder's rung sequencing (dem.ladder.rung_check / next_rung), on a scripted
assembly: a rung ends when its equilibrium is reached (confirmed on the conservative forces)
or at its step cap (the last rung's cap is its own), its state is kept with its target
pressure, the bookkeeping restarts for the next rung, and the stage ends after the last;
with ``cell_shear = "release"`` the last rung first frees the tilt, then goes on to σ_xy = 0."""
from types import SimpleNamespace

import numpy as np
import pytest

from dem import ladder
from dem.params import AssemblyParams, ContactParams

OK = {"max_force": 1e-6, "max_torque_R": 1e-6, "stress_err": 1e-5, "ke": 1e-14, "phi": 0.8, "z": 3.2}
MOVING = dict(OK, max_force=1e-2, stress_err=0.3, ke=1e-6)


class FakeSim:
    def __init__(self, static_force=0.0):
        self.radius = np.full(4, 0.5)
        self.L = np.array([4.0, 2.0])  # the cell's lengths: the rung's history records its aspect
        self.static_force = static_force
        self.rebuilds = 0

    def static_forces(self):
        f = np.zeros((4, 2))
        f[0, 0] = self.static_force
        return f, np.zeros(4)

    def rebuild(self):
        self.rebuilds += 1

    def to_packing(self, seed, config):
        return SimpleNamespace(seed=seed, pressure_target=None)

    def set_fire(self, on):
        pass


class FakeAssembly(SimpleNamespace):
    def install(self):
        self.installs += 1

    def checkpoint(self):
        self.checkpoints += 1


def _assembly(**ap):
    ap = AssemblyParams(**{"pressures": [0.1, 0.3, 1.0], "rung_max_steps": 1000, "final_rung_max_steps": 3000,
                           "check_every": 100, "checkpoint_steps": 1000, **ap})
    return FakeAssembly(ap=ap, cp=ContactParams(), sim=FakeSim(), stage="ladder", rung=0, stage_steps=0,
                        history=[], ladder=[], mass_factor=4.0, relaxing=True, relax_at=50,
                        creep=dict(ladder.creep_state(), switches=2), shear_at=None, mu_at=None, config={},
                        gs={}, installs=0, checkpoints=0)


@pytest.fixture
def metrics(monkeypatch):
    box = {"m": dict(OK)}
    monkeypatch.setattr(ladder, "live_metrics", lambda sim, P, mean_only=False, shear=False: dict(box["m"]))
    monkeypatch.setattr(ladder, "_relaxation", lambda a, m: None)
    return box


def test_rungs_follow_each_other_to_the_end(metrics):
    a = _assembly()
    logged = []
    for k, P in enumerate(a.ap.pressures):
        a.stage_steps = 200
        assert ladder.rung_check(a, log=logged.append)
        assert a.rung == k + 1 and a.stage_steps == 0
        assert a.ladder[-1].pressure_target == P and len(a.ladder) == k + 1
        h = a.history[-1]
        assert h["rung"] == k and h["pressure_target"] == P and h["converged"] and h["steps"] == 200
        # without preconsolidation every rung loads, at the law's friction, in the cell's aspect
        assert h["kind"] == "load" if k < 2 else h["kind"] == "top"
        assert h["mu"] == a.cp.mu and h["aspect"] == 2.0
    assert a.stage == "done" and logged == a.history and a.sim.rebuilds == 3
    # each new rung restarts its bookkeeping and is checkpointed; the stage's end is not
    assert a.checkpoints == 2 and a.mass_factor == 1.0 and not a.relaxing and a.relax_at is None
    assert a.creep == ladder.creep_state()
    # the first rung's bookkeeping is the one it ran with
    assert a.history[0]["cell_mass_factor"] == 4.0 and a.history[0]["creep_switches"] == 2


def test_a_rung_goes_on_until_its_equilibrium_or_its_cap(metrics):
    a = _assembly()
    metrics["m"] = dict(MOVING)
    a.stage_steps = 900
    assert not ladder.rung_check(a) and a.rung == 0 and not a.history and not a.ladder
    a.stage_steps = 1000  # the cap of a rung but the last
    assert ladder.rung_check(a)
    assert a.rung == 1 and not a.history[-1]["converged"]
    # each criterion alone keeps the rung going
    for key, bad in (("max_force", 2e-4), ("max_torque_R", 2e-4), ("stress_err", 2e-3), ("ke", 1e-9)):
        metrics["m"] = dict(OK, **{key: bad})
        a.stage_steps = 500
        assert not ladder.rung_check(a), key
    # the last rung has its own cap
    metrics["m"] = dict(OK)
    a.stage_steps = 100
    assert ladder.rung_check(a) and a.rung == 2
    metrics["m"] = dict(MOVING)
    a.stage_steps = 1000
    assert not ladder.rung_check(a) and a.rung == 2
    a.stage_steps = 3000
    assert ladder.rung_check(a) and a.stage == "done" and not a.history[-1]["converged"]


def test_equilibrium_is_confirmed_on_the_conservative_forces(metrics):
    a = _assembly()
    a.sim.static_force = 1e-3  # the live (damped) forces look settled, the conservative ones do not
    a.stage_steps = 100
    assert not ladder.rung_check(a) and a.rung == 0
    a.sim.static_force = 1e-5
    assert ladder.rung_check(a) and a.history[-1]["converged"]
    assert a.history[-1]["max_force"] == pytest.approx(1e-5)


def test_release_frees_the_tilt_on_the_last_rung_first(metrics):
    a = _assembly(cell_shear="release")
    for _ in range(2):
        assert ladder.rung_check(a)
    assert a.rung == 2 and a.shear_at is None and not ladder.shear_on(a)
    a.stage_steps = 700
    installs = a.installs
    assert not ladder.rung_check(a)  # equilibrium in the rectangular cell: the tilt is freed
    assert a.shear_at == 700 and a.installs == installs + 1 and ladder.shear_on(a) and a.rung == 2
    a.stage_steps = 900
    assert ladder.rung_check(a) and a.stage == "done" and a.history[-1]["shear_at"] == 700
