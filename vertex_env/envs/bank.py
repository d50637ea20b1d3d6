"""Banks of warmed-up start states: made once per scene, cached on disk, reproducible from a seed.

An environment starts its episodes from a tissue that has already left the artificial
perturbed lattice: state ``i`` of the bank is the paper's perturbed hexagonal lattice of the
scene seeded with ``seeds[i]`` (drawn from ``numpy.random.default_rng(bank_seed)``), run for
``warmup`` time units at the scene's uniform zeta. A reset copies one of them into the env's
simulation (``Simulation.restore``: in place, a few tens of microseconds), so the warm-up is paid
once per machine instead of once per episode.

Where banks live: ``$VERTEX_ENV_BANK_DIR`` if set, else ``$XDG_CACHE_HOME/vertex_env/banks``
(``~/.cache/vertex_env/banks``), one folder per bank named by a digest of what makes it: the
scene (without its seed and threads), ``warmup``, the size, ``bank_seed`` and a digest of the
simulator's source files (a change of the core, which changes trajectories bit for bit, makes a
new bank). Each folder holds ``bank.json`` and one ``Simulation`` checkpoint per state. A bank
is made on first use (the states of a bank advance together in one ``SimulationBatch`` call,
one per thread, bit-identical to making them one by one), written to a temporary folder and
renamed into place, so concurrent processes never see half a bank. Within a process, banks are
shared by every env that asks for the same one.

Separate banks (``bank_seed``) keep start states apart: training on bank 0 and evaluating on
bank 1 means no evaluation episode starts from a state seen in training.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from ..scene import Scene
from ..simulation import NumericalInstabilityError, Simulation

BANK_FORMAT = 1
_BANKS: dict = {}       # key -> StartBank, shared within the process
_CORE_DIGEST: list = []


def bank_root() -> Path:
    """The folder that holds the banks (see the module docstring)."""
    env = os.environ.get("VERTEX_ENV_BANK_DIR")
    if env:
        return Path(env)
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return base / "vertex_env" / "banks"


def core_digest() -> str:
    """sha1 of the simulator's sources (every module of the package but the envs, the
    multi-agent layer and the table of ids): the states of a bank depend on them bit for bit."""
    if not _CORE_DIGEST:
        package = Path(__file__).resolve().parent.parent
        digest = hashlib.sha1()
        for path in sorted(package.rglob("*.py")):
            rel = path.relative_to(package)
            if rel.parts[0] in ("envs", "marl", "registry.py"):  # no physics there
                continue
            digest.update(str(rel).encode())
            digest.update(path.read_bytes())
        _CORE_DIGEST.append(digest.hexdigest()[:16])
    return _CORE_DIGEST[0]


def state_seeds(bank_seed: int, size: int) -> np.ndarray:
    """The lattice seeds of the states of bank ``bank_seed``: the first ``size`` draws of
    ``numpy.random.default_rng(bank_seed).integers(0, 2**31 - 1)`` (a larger bank of the same
    seed starts with the same states)."""
    return np.random.default_rng(int(bank_seed)).integers(0, 2**31 - 1, int(size))


def bank_key(scene: Scene, warmup: float, size: int, bank_seed: int) -> str:
    """The digest naming a bank (scene without seed and threads, warm-up, size, seed, core)."""
    fields = scene.to_dict()
    fields.pop("seed", None)
    fields.pop("threads", None)
    record = {"format": BANK_FORMAT, "scene": fields, "warmup": float(warmup),
              "size": int(size), "bank_seed": int(bank_seed), "core": core_digest()}
    text = json.dumps(record, sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:20]


def make_states(scene: Scene, warmup: float, size: int, bank_seed: int) -> list:
    """The states of a bank, made now (no cache): ``size`` simulations advanced ``warmup``."""
    seeds = state_seeds(bank_seed, size)
    base = scene.replace(threads=1)
    sims = [Simulation(base.replace(seed=int(s))) for s in seeds]
    n = int(round(float(warmup) / scene.dt))
    if abs(n * scene.dt - warmup) > 1e-9 * max(1.0, warmup):
        raise ValueError(f"warmup = {warmup} is not a whole number of steps dt = {scene.dt}")
    if n > 0:
        if scene.integrator == "adaptive":
            for sim in sims:
                sim.run(warmup)
        else:
            _warm_up(sims, seeds, base, n, bank_seed)
    if scene.threads != 1:
        sims = [s.copy(s.scene.replace(threads=scene.threads)) for s in sims]
    return sims


def _warm_up(sims, seeds, base, n, bank_seed):
    """Advance every state ``n`` steps; a state whose warm-up fails (its tissue left the regime
    the scene's rules describe) is replaced by a lattice of the next spare seed (the stream
    ``default_rng([bank_seed, 1])``, apart from the bank's own seeds), at most ``len(sims)``
    times in all; the replacements are reported in a warning. A bank whose states all warm up
    is the same as without this rule."""
    import warnings

    from ..batch import SimulationBatch

    spare = np.random.default_rng([int(bank_seed), 1]).integers(0, 2**31 - 1, len(sims))
    todo, used, replaced = list(range(len(sims))), 0, []
    while todo:
        batch = SimulationBatch([sims[i] for i in todo])
        batch.step(n)
        failed = sorted(batch.errors)
        if not failed:
            break
        if used + len(failed) > len(spare):
            b, exc = failed[0], batch.errors[failed[0]]
            raise NumericalInstabilityError(
                f"making start state {todo[b]} (lattice seed {int(seeds[todo[b]])}) of the bank: "
                f"{exc} ({used} states replaced already)", time=exc.time, step=exc.step,
                reason=exc.reason, cells=exc.cells, junctions=exc.junctions)
        redo = []
        for b in failed:
            i = todo[b]
            replaced.append((i, int(seeds[i]), int(spare[used]), batch.errors[b].reason))
            seeds[i] = spare[used]
            sims[i] = Simulation(base.replace(seed=int(spare[used])))
            used += 1
            redo.append(i)
        todo = redo
    if replaced:
        warnings.warn("bank: start states whose warm-up failed were replaced (state, old "
                      f"lattice seed, new lattice seed, reason): {replaced}", RuntimeWarning)


class StartBank:
    """The warmed-up start states of one scene (``StartBank.get``); ``state(i)`` is one of them.

    A bank read from disk loads each state when it is first asked for (about 10 ms at 16x16),
    so a process pays only for the states its episodes use."""

    def __init__(self, scene, warmup, size, bank_seed, states, key, path=None):
        self.scene = scene
        self.warmup = float(warmup)
        self.size = int(size)
        self.bank_seed = int(bank_seed)
        self._states = list(states) if states is not None else [None] * self.size
        self.key = key
        self.path = path
        self.seeds = state_seeds(bank_seed, size)

    def __len__(self):
        return self.size

    def state(self, i: int) -> Simulation:
        """State ``i`` (do not advance it: copy it, or ``restore`` a simulation from it)."""
        i = int(i)
        if not 0 <= i < self.size:
            raise IndexError(f"bank state {i} out of range [0, {self.size})")
        if self._states[i] is None:
            sim = Simulation.load(self.path / f"state_{i:04d}.npz")
            if self.scene.threads != 1:
                sim = sim.copy(sim.scene.replace(threads=self.scene.threads))
            self._states[i] = sim
        return self._states[i]

    @property
    def states(self) -> list:
        """Every state (loading those not yet loaded)."""
        return [self.state(i) for i in range(self.size)]

    @classmethod
    def get(cls, scene: Scene, warmup: float, size: int, bank_seed: int,
            cache: bool = True) -> "StartBank":
        """The bank of these parameters: from this process, from disk, or made (and saved)."""
        key = bank_key(scene, warmup, size, bank_seed)
        want = (key, scene.threads)
        if cache and want in _BANKS:
            return _BANKS[want]
        folder = bank_root() / key
        if cache and _complete(folder, size):
            bank = cls(scene, warmup, size, bank_seed, None, key, folder)
        else:
            states = make_states(scene, warmup, size, bank_seed)
            if cache:
                _save(folder, states, scene, warmup, size, bank_seed, key)
            bank = cls(scene, warmup, size, bank_seed, states, key, folder if cache else None)
        if cache:
            _BANKS[want] = bank
        return bank


def _record(scene, warmup, size, bank_seed, key):
    return {"format": BANK_FORMAT, "key": key, "scene": scene.replace(seed=0).to_dict(),
            "warmup": float(warmup), "size": int(size), "bank_seed": int(bank_seed),
            "seeds": [int(s) for s in state_seeds(bank_seed, size)], "core": core_digest()}


def _save(folder: Path, states, scene, warmup, size, bank_seed, key):
    """Write the bank atomically (a temporary folder renamed into place); a failure to write
    (read-only cache) only costs making the bank again next time."""
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{key}-", dir=folder.parent))
        for i, sim in enumerate(states):
            sim.save(tmp / f"state_{i:04d}.npz")
        (tmp / "bank.json").write_text(json.dumps(_record(scene, warmup, size, bank_seed, key),
                                                  indent=1, default=str))
        try:
            os.rename(tmp, folder)
        except OSError:  # another process wrote it first: keep theirs
            shutil.rmtree(tmp, ignore_errors=True)
    except OSError:
        pass


def _complete(folder: Path, size) -> bool:
    """Whether ``folder`` holds a whole bank (it is renamed into place only when complete)."""
    meta = folder / "bank.json"
    if not meta.exists():
        return False
    try:
        record = json.loads(meta.read_text())
    except (OSError, ValueError):
        return False
    return record.get("format") == BANK_FORMAT and record.get("size") == size and all(
        (folder / f"state_{i:04d}.npz").exists() for i in range(size))
