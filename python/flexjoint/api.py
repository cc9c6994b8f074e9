"""Python face of the C API: `Simulation` (a handle, one step at a time or in
batches) and `simulate(config)` (one batch call for a whole run)."""
from __future__ import annotations

import json
import math
import numbers
import os
import sys
import tempfile
import threading
import weakref
from pathlib import Path
from typing import Mapping

import numpy as np

from . import _lib
from ._lib import FlexjointError
from .config import Config, ConfigError, check_output_size, output_rows, resolve, to_c_struct

# The arrays of a run: the library's output signals of fj_sim_run (outputs.def), in its order.
RUN_FIELDS = tuple(o.name for o in _lib.SIM_OUTPUTS)
_INT_FIELDS = tuple(o.name for o in _lib.SIM_OUTPUTS if o.is_int)
_WIDTH = {o.name: o.cols for o in _lib.SIM_OUTPUTS if o.cols > 1}
_SAMPLE_FIELDS = tuple(o for o in _lib.SIM_OUTPUTS if o.sample_offset is not None)
CHUNK_SAMPLES = 65536  # scratch of a run with simulation.log_every > 1 (about 11 MB)


class Run(dict):
    """The arrays of one run (a dict with attribute access):

    t (N) s; x (N, 4) [q1, q1', q2, q2']; u (N) N m; y_ref (N) rad;
    z_hat (N, 4) K-filter estimate (true params for open-loop, estimated for
    adsc, NaN otherwise); z_hat_true_params (N, 4); theta_hat (N, 4) (adsc);
    status (N) int32 (0, or the stop code from the stop on); y_meas (N) the
    controller's reading of q1; flags (N) int32 (1: u clamped to the torque
    limit, 2: theta_hat clamped to its bounds, 4: reading rejected (u held),
    8: re-acquired, 16: frozen sensor, 32: filters restarted); diverged_at
    (s, NaN if the run did not stop); config (JSON string of the resolved
    configuration); n_valid (rows before the stop).
    """

    __getattr__ = dict.__getitem__

    def save(self, path) -> Path:
        """Write the run as .npz (the suffix is added if missing), atomically:
        a temporary file in the same directory, then a rename, so an
        interrupted run never leaves a partial file. Returns the path."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, **{k: v for k, v in self.items()})
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise
        return path

    @property
    def diverged(self) -> bool:
        return not math.isnan(self["diverged_at"])


def _ptr(a: np.ndarray):
    return _lib.array_ptr(a)


def install_reference_samples(handle, samples) -> int:
    """fj_sim_set_reference_samples(handle, samples' breaks and coefficients): the status (the message is
    the handle's last error). Simulation.set_reference_samples and the sweep's runs use it."""
    b, c = samples.breaks, np.ascontiguousarray(samples.coefs)
    return _lib.fj_sim_set_reference_samples(handle, _ptr(b), b.size, _ptr(c), c.size, samples.degree,
                                             samples.continuity_tolerance)


class Simulation(_lib.HandleOwner):
    """A closed-loop simulation handle.

    Threads: distinct Simulations are independent and may run in different
    threads at once (`run` is one C call that releases the GIL); one Simulation
    must not be called from two threads at the same time (no lock: serialize the
    calls); it may be handed to another thread between calls. `simulate` and
    `flexjoint.sweep` make their own handles and are safe from any thread.

    >>> with Simulation({"controller": {"kind": "dsc"}}) as sim:
    ...     sample = sim.step()
    """

    _closed_message = "simulation is closed"

    def __init__(self, config: Mapping | Config | None = None, *, reference_samples=None):
        self.config = config if isinstance(config, Config) else Config(config)
        # reference.kind = samples: a Config cannot hold the samples (the library refuses the kind without
        # them), so the configuration keeps the sine kind and the samples are installed after the create.
        if reference_samples is not None and self.config.data["reference"]["kind"] == "moves":
            raise ConfigError("reference_samples given with reference.kind = moves: leave the kind out (the samples "
                              "replace the sine reference)", _lib.ERR_BAD_KIND)
        self.reference_samples = None
        cfg = self.config.to_c()
        status, handle, message = _lib.create(_lib.fj_sim_create, cfg.buffer, _lib.SimHandle)
        if status != _lib.OK:
            raise FlexjointError(message, status)
        self._handle = handle
        self._finalizer = weakref.finalize(self, _lib.fj_sim_destroy, handle)
        self._sample = _lib.Sample()
        if reference_samples is not None:
            self.set_reference_samples(reference_samples)

    def _config_json(self) -> str:
        """The configuration of the run as JSON; with samples, reference.kind = samples and their shape."""
        if self.reference_samples is None:
            return self.config.to_json()
        data = json.loads(self.config.to_json())
        rs = self.reference_samples
        data["reference"]["kind"] = "samples"
        data["reference"]["samples"] = {"segments": int(rs.coefs.shape[0]), "degree": rs.degree,
                                        "start": float(rs.breaks[0]), "end": rs.duration,
                                        "continuity_tolerance": rs.continuity_tolerance}
        return json.dumps(data)

    def set_reference_samples(self, samples) -> None:
        """reference.kind = samples with these `flexjoint.ReferenceSamples` (copied by the library);
        the simulation is configured again and back at t = 0. Refused (nothing changes) with the
        library's message, e.g. a break where y_d^(0..4) jumps."""
        from .trajectory import ReferenceSamples
        if not isinstance(samples, ReferenceSamples):
            raise ConfigError(f"reference_samples must be a flexjoint.ReferenceSamples (got {type(samples).__name__})",
                              _lib.ERR_BAD_KIND)
        status = install_reference_samples(self.handle, samples)
        if status != _lib.OK:   # a bad reference is a configuration error, in the library's words
            raise ConfigError((_lib.fj_sim_last_error(self.handle) or b"").decode() or _lib.status_string(status),
                              status)
        self.reference_samples = samples

    def reset(self) -> None:
        _lib.check(_lib.fj_sim_reset(self.handle), self.handle, "reset")

    @property
    def time(self) -> float:
        status, t = _lib.call_out(_lib.fj_sim_time, self.handle)
        _lib.check(status, self.handle)
        return t

    @property
    def stopped_at(self) -> float:
        status, t = _lib.call_out(_lib.fj_sim_stopped_at, self.handle)
        _lib.check(status, self.handle)
        return t

    # -- changes during a run -----------------------------------------------------
    def set_plant_params(self, I: float, J: float, K: float, Mgl: float) -> None:
        """Payload change from the next step on."""
        p = np.ascontiguousarray([I, J, K, Mgl], dtype=np.float64)
        _lib.check(_lib.fj_sim_set_plant_params(self.handle, _ptr(p), p.size), self.handle,
                   "set_plant_params")

    def set_controller(self, controller: Mapping) -> None:
        """New controller gains (a `controller` section; missing keys keep the
        current values)."""
        data = self.config.to_dict()
        data["controller"].update(controller)
        resolved = resolve(data)
        c = to_c_struct(resolved)  # fj_sim_set_controller reads its controller.* keys
        _lib.check(_lib.fj_sim_set_controller(self.handle, c.buffer, _lib.CONFIG_SIZE), self.handle,
                   "set_controller")
        self.config = Config(resolved)

    # -- stepping ----------------------------------------------------------------
    def step(self) -> dict:
        """One sample (one ctypes call). Raises FlexjointError when the run
        stops (status diverged / controller_fault) or has stopped."""
        s = self._sample
        status = _lib.fj_sim_step(self.handle, *_lib.struct_args(s))
        _lib.check(status, self.handle, "step")
        return {o.name: (np.array(getattr(s, o.name)[:]) if o.cols > 1 else getattr(s, o.name))
                for o in _SAMPLE_FIELDS}

    def step_u(self) -> float:
        """One sample, returning only u (the cheapest per-step call)."""
        s = self._sample
        _lib.check(_lib.fj_sim_step(self.handle, *_lib.struct_args(s)), self.handle, "step")
        return s.u

    def run(self, n_steps: int) -> Run:
        """n_steps samples in one batch call. A stop (divergence, controller
        fault) does not raise: the rows from the stop on are NaN, `status`
        holds the code and `diverged_at` the time.

        With simulation.log_every = L > 1 only every L-th sample is kept
        (samples 0, L, 2L, ...; the loop still runs every sample), stepped in
        chunks of CHUNK_SAMPLES so memory stays bounded. The output size is
        checked against simulation.max_output_bytes before anything is
        allocated; `n_valid` counts the kept rows before the stop."""
        if isinstance(n_steps, float) and n_steps.is_integer():
            n_steps = int(n_steps)
        if not isinstance(n_steps, numbers.Integral) or isinstance(n_steps, bool):
            raise FlexjointError(f"run: n_steps must be an integer (got {n_steps!r})", _lib.ERR_OUT_OF_RANGE)
        n = int(n_steps)
        if n < 0:
            raise FlexjointError(f"run: n_steps must be >= 0 (got {n_steps})", _lib.ERR_OUT_OF_RANGE)
        check_output_size(self.config.data, n)
        every = self.config.data["simulation"]["log_every"]
        if every == 1:
            out, buffers = _output_arrays(n)  # one reused block (see _output_arrays)
            status, n_valid = self._batch(out, n, buffers)
        else:
            out = _alloc(output_rows(n, every))
            status, n_valid = self._strided(out, n, every)
        run = Run(out)
        run["n_valid"] = n_valid
        run["diverged_at"] = float(self.stopped_at)
        run["stop_message"] = (_lib.fj_sim_last_error(self.handle) or b"").decode() if status else ""
        run["config"] = self._config_json()
        return run

    def _batch(self, out: dict, n: int, b=None) -> tuple[int, int]:
        if b is None:
            b = _run_buffers(out)
        status, n_valid = _lib.call_out(_lib.fj_sim_run, self.handle, n, *_lib.struct_args(b), ctype=_lib.c_size_t)
        if status < 0:
            _lib.check(status, self.handle, "run")
        return status, int(n_valid)

    def _strided(self, out: dict, n: int, every: int) -> tuple[int, int]:
        """Keep samples 0, every, 2 every, ... of n, stepping CHUNK_SAMPLES at a time."""
        scratch = _alloc(min(n, CHUNK_SAMPLES))
        dt = self.config.data["simulation"]["dt"]
        k = 0  # samples done
        while k < n:
            m = min(CHUNK_SAMPLES, n - k)
            status, nv = self._batch(scratch, m)
            j0 = (-k) % every  # first kept sample in this chunk
            if j0 < m:
                src = slice(j0, m, every)
                dst = slice((k + j0) // every, (k + m - 1) // every + 1)
                for name in RUN_FIELDS:
                    out[name][dst] = scratch[name][src]
            if status != _lib.OK:
                stop = k + nv  # sample index of the stop
                first = -(-(k + m) // every)  # kept rows after this chunk: stopped too
                if first < len(out["t"]):
                    t_stop = float(scratch["t"][nv])
                    idx = np.arange(first, len(out["t"])) * every
                    out["t"][first:] = t_stop + (idx - stop) * dt
                    for name in RUN_FIELDS:
                        if name == "t":
                            continue
                        out[name][first:] = status if name == "status" else (0 if name == "flags" else np.nan)
                return status, -(-stop // every)
            k += m
        return _lib.OK, len(out["t"])


def _run_buffers(out: dict):
    """The C struct of pointers into the arrays of `out` (which must outlive it)."""
    b = _lib.RunBuffers()
    for name in RUN_FIELDS:
        a = out[name]
        setattr(b, name, _lib.array_ptr(a, _lib.c_int32 if name in _INT_FIELDS else _lib.c_double))
        setattr(b, name + "_len", a.size)
    return b


def _alloc(rows: int) -> dict:
    return {name: np.empty((rows, _WIDTH[name]) if name in _WIDTH else rows,
                           dtype=np.int32 if name in _INT_FIELDS else np.float64) for name in RUN_FIELDS}


def validate(config: Mapping | Config | None = None) -> Config:
    """The resolved configuration, validated by the C library (as a run
    would be); raises ConfigError naming the key."""
    return config if isinstance(config, Config) else Config(config)


_BLOCKS = threading.local()


def _output_arrays(n: int) -> dict:
    """The arrays of a run of n samples: views into one block of memory. The block of the previous
    run of this length (and thread) is reused when nothing references it any more (the caller
    dropped that Run): its pages are mapped and warm, so the batch call does not pay a page fault and
    the kernel's zeroing for each of its ~3.5 MB (20 s at 1 kHz) again. A Run that is kept keeps its
    block; the next call then takes a new one."""
    blocks = getattr(_BLOCKS, "by_n", None)
    if blocks is None:
        blocks = _BLOCKS.by_n = {}
    block, buffers = blocks.get(n, (None, None))
    # references: the dict's tuple, the local name and getrefcount's argument; a live view of a Run adds more
    if block is None or sys.getrefcount(block) > 3:
        doubles = sum(_WIDTH.get(f, 1) for f in RUN_FIELDS if f not in _INT_FIELDS)
        ints = len(_INT_FIELDS)
        block = np.empty(n * (8 * doubles + 4 * ints), dtype=np.uint8)
        buffers = None
        if len(blocks) > 4:
            blocks.clear()
    out, off = {}, 0
    for name in RUN_FIELDS:
        if name in _INT_FIELDS:
            continue
        w = _WIDTH.get(name, 1)
        a = block[off:off + 8 * n * w].view(np.float64)
        out[name] = a.reshape(n, w) if w > 1 else a
        off += 8 * n * w
    for name in _INT_FIELDS:
        out[name] = block[off:off + 4 * n].view(np.int32)
        off += 4 * n
    if buffers is None:  # the C struct of pointers into the block (kept with it: ~10 ctypes casts saved per call)
        buffers = _run_buffers(out)
        blocks[n] = (block, buffers)
    return out, buffers


def _params_array(I, J, K, Mgl):
    return np.ascontiguousarray([I, J, K, Mgl], dtype=np.float64)


def canonical_params(I: float, J: float, K: float, Mgl: float) -> tuple[float, float, float, float]:
    """(a1, a2, a3, b0) of the canonical form, computed by the C++ core."""
    p = _params_array(I, J, K, Mgl)
    out = np.empty(4)
    _lib.check(_lib.fj_canonical_params(_ptr(p), 4, _ptr(out), 4),
               what=f"canonical_params(I={I}, J={J}, K={K}, Mgl={Mgl})")
    return tuple(float(v) for v in out)


def _map_states(fn, name, states, I, J, K, Mgl):
    p = _params_array(I, J, K, Mgl)
    a = np.ascontiguousarray(states, dtype=np.float64)
    if a.shape[-1] != 4:
        raise FlexjointError(f"{name}: states must have 4 columns (got shape {a.shape})", _lib.ERR_BAD_LENGTH)
    out = np.empty_like(a)
    _lib.check(fn(_ptr(p), 4, _ptr(a), a.size, _ptr(out), out.size), what=name)
    return out


def x_to_z(x, I: float, J: float, K: float, Mgl: float) -> np.ndarray:
    """Canonical coordinates z = T x of states x (..., 4), by the C++ core."""
    return _map_states(_lib.fj_x_to_z, "x_to_z", x, I, J, K, Mgl)


def z_to_x(z, I: float, J: float, K: float, Mgl: float) -> np.ndarray:
    """Physical state x = T^-1 z of canonical states z (..., 4), by the C++ core."""
    return _map_states(_lib.fj_z_to_x, "z_to_x", z, I, J, K, Mgl)


def simulate(config: Mapping | Config | None = None, *, reference_samples=None) -> Run:
    """Run one configuration (a nested mapping as in the TOML, or a Config)
    from t = 0 to simulation.duration in one batch call; returns the Run.
    reference_samples: a `flexjoint.ReferenceSamples` (reference.kind = samples); a run past their
    last break needs them to end at rest (ReferenceSamples.check_end)."""
    cfg = config if isinstance(config, Config) else Config(config)
    if reference_samples is not None and hasattr(reference_samples, "check_end"):
        reference_samples.check_end(cfg.data["simulation"]["duration"])
    with Simulation(cfg, reference_samples=reference_samples) as sim:
        return sim.run(cfg.n_samples)
