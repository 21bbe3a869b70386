"""A ROM as C: ``model.h`` (its weights, normalisers, input set and flight condition as constants,
for ``fmu.c``) and the compiled step that :class:`rbfnet.rom.Stepper` runs.

``fmu.c`` is one step of a ROM (its secondaries first, the input formula, the memory, a physics
model's chain, the map, the bound), behind the FMI 2.0 functions (:mod:`rbfnet.fmu` zips it into
an FMU) and behind three plain entry points for a caller that owns the run's memory
(``rbfnet_stepper_size``, ``_reset``, ``_step``). :func:`step_library` compiles it with this ROM's
``model.h`` into the kernel's cache (:func:`rbfnet.kernel.build`, keyed by every file), so that
``rom.stepper()`` takes one C call a step where it builds: the FMU's own arithmetic, which the FMU
tests hold to ``ROM.predict`` to 1e-10.

This module knows the ROM by its attributes (``stages()``, ``net``, ``inputs``...), not by import:
:mod:`rbfnet.rom` imports it.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import uuid
from pathlib import Path

import numpy as np

from . import chain, kernel, similarity
from . import inputs as inp
from .ccode import formulas_header
from .inputs import memory_gains
from .similarity import TIME_BASE_CODES

#: the C the FMU and the compiled stepper build from (fmu.c includes the other two)
SOURCE = Path(__file__).with_name("fmu.c")
KERNEL = Path(__file__).with_name("kernel.c")
CHAIN = chain.C_SOURCE
#: the motion inputs: name, unit, description; the last two only where the input set needs them
MOTION = (
    ("theta", "rad", "pitch angle, nose up"),
    ("theta_dot", "rad/s", "pitch rate"),
    ("h", "m", "plunge displacement, up"),
    ("h_dot", "m/s", "plunge velocity, up"),
    ("theta_ddot", "rad/s2", "pitch acceleration"),
    ("h_ddot", "m/s2", "plunge acceleration, up"),
)
_INPUT_CODES = {"effective": 0, "paper": 1}
# flags: no -ffast-math (the FMU reproduces ROM.predict to rounding), hidden symbols but the fmi2 API
FLAGS = ["-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-std=c99"]


def motion_names(rom) -> tuple[str, ...]:
    """The FMU's motion inputs for ``rom``: theta, theta_dot, h, h_dot, and theta_ddot, h_ddot
    where an input set of the ROM (or of a secondary) needs them (the effective set's alpha_e rate)
    or a physics model's states do (``model.states``: the rate of alpha_34 in the B-L chain)."""
    n = 6 if any(r.inputs == "effective" or r.states is not None for r in rom.stages()) else 4
    return tuple(name for name, _, _ in MOTION[:n])


def _c_array(name: str, values) -> str:
    a = np.asarray(values, dtype=np.float64).reshape(-1)
    if not np.isfinite(a).all():
        raise ValueError(f"the ROM's {name} has non-finite values: it cannot be exported")
    if a.size == 0:
        a = np.zeros(1)  # C has no empty arrays; never read
    # repr() of a float64 is the shortest decimal that reads back to the same double (strtod)
    body = ",".join(repr(float(v)) for v in a)
    return f"static const double {name}[{a.size}] = {{{body}}};\n"


def model_header(rom) -> tuple[str, str]:
    """``model.h``, the constants of ``rom`` (and its secondaries) that ``fmu.c`` runs on, and the
    FMU's GUID (a hash of them: the same ROM exports with the same GUID)."""
    roms = rom.stages()
    if any(r.states is not None for r in roms) and rom.across_mach:
        raise ValueError(
            "the FMU export: a ROM across Mach numbers that reads a physics model's states (model.states) is not "
            "exported (the model's constants would follow M at every step)"
        )
    lines = []  # the arrays, then the table of ROMs
    structs = []
    n_motion = len(motion_names(rom))
    max_d = max_k = max_m = max_p = max_n = 1
    for i, r in enumerate(roms):
        if r.inputs not in _INPUT_CODES:
            raise ValueError(f"the FMU export knows the input sets {', '.join(_INPUT_CODES)}, not {r.inputs!r}")
        net, c = r.net, r.condition
        # a Mach-scheduled head and linear term: W, L (at M_ref) here, W_j, L_j below; the FMU adds
        # them up at its Mach number
        arr = (net.specialise(0.0) if net.n_powers else net)._kernel_arrays()
        n, p, lead, m = net.n_lags, net.n_out, net.lead, net.n_in
        K = arr["W"].shape[1]
        D = n * p + (n + lead) * m
        max_d, max_k, max_m, max_p, max_n = max(max_d, D), max(max_k, K), max(max_m, m), max(max_p, p), max(max_n, n)
        gains = memory_gains(r.memory, r.dt_s, c) if r.memory else np.zeros(0)
        named = {
            "mem": gains,
            "inv_tau": 1.0 / np.asarray(r.memory, dtype=float) if r.memory else np.zeros(0),
            "u_mean": r.u_norm.mean,
            "u_std": r.u_norm.std,
            "y_mean": r.y_norm.mean,
            "y_std": r.y_norm.std,
            "c": arr["c"],
            "w": arr["w"],
            "W": arr["W"],
            "L": arr["L"],
            "bias": arr["bias"],
            "W_s": net.head_s.detach().cpu().double().numpy() if net.head_order else np.zeros(0),  # (q, p, K)
            "bias_s": net.bias_s.detach().cpu().double().numpy() if net.head_order else np.zeros(0),  # (q, p)
            "L_s": net.lin_s.detach().cpu().double().numpy() if net.linear_order else np.zeros(0),  # (r, p, D)
            # model.states: the physics model's chain constants, in the order fmu.c's BL_* reads
            "bl": (
                chain.step_module(r.states, c, r.dt_s, r.state_constants).constants()
                if r.states is not None
                else np.zeros(0)
            ),
        }
        for key, val in named.items():
            lines.append(_c_array(f"rom{i}_{key}", val))
        sec = i + 1 if r.secondary is not None else -1
        structs.append(
            "    {"
            + ", ".join(
                [
                    f"{n}, {p}, {lead}, {m}, {net._ry}, {net._ru}, {K}",
                    str(_INPUT_CODES[r.inputs]),
                    f"{len(inp.INPUT_SETS[r.inputs][0])}, {len(r.memory)}",
                    str(int(bool(r.with_mach))),
                    ", ".join(repr(float(v)) for v in (c.velocity_mps, c.chord_m, c.pivot_xc, c.mach)),
                    str(sec),
                    str(int(r.residual)),
                    repr(float(r.divergence_bound())),
                    ", ".join(
                        f"rom{i}_{k}" for k in ("mem", "u_mean", "u_std", "y_mean", "y_std", "c", "w", "W", "L", "bias")
                    ),
                    # across Mach numbers (rbfnet.similarity): time base, load scaling, scheduled inputs
                    str(TIME_BASE_CODES[r.time_base]),
                    str(similarity.LOAD_SCALING_CODES[r.load_scaling]),
                    str(int(r.mach_order)),
                    f"{float(c.speed_of_sound_mps)!r}, {float(r.dt_s)!r}",
                    f"rom{i}_inv_tau",
                    f"{int(net.head_order)}, rom{i}_W_s, rom{i}_bias_s",
                    f"{int(net.linear_order)}, rom{i}_L_s",
                    # how many of the chain's channels the ROM reads (0: no states)
                    f"{len(inp.STATE_CHANNELS[r.states]) if r.states is not None else 0}, rom{i}_bl",
                ]
            )
            + "}"
        )
    # the primary's base channels and their training ranges (ROM.range_report)
    base = rom.base_names()
    # the Mach-scheduled channels are judged through M and the motion (as ROM.range_report does)
    on = [int(ch in rom.input_range and "*dM" not in ch) for ch in base]
    lo = [float(rom.input_range[ch][0]) if ch in rom.input_range else 0.0 for ch in base]
    hi = [float(rom.input_range[ch][1]) if ch in rom.input_range else 0.0 for ch in base]
    lines.append(_c_array("RBFNET_RANGE_LO", lo))
    lines.append(_c_array("RBFNET_RANGE_HI", hi))
    lines.append(f"static const int RBFNET_RANGE_ON[{len(on)}] = {{{','.join(map(str, on))}}};\n")
    lo_m, hi_m = rom.mach_range() or (rom.condition.mach, rom.condition.mach)
    head = [
        f"#define RBFNET_N_ROM {len(roms)}\n",
        f"#define RBFNET_P {rom.net.n_out}\n",
        f"#define RBFNET_N_MOTION {n_motion}\n",
        f"#define RBFNET_N_BASE {len(base)}\n",
        f"#define RBFNET_DT {float(rom.dt_s)!r}\n",
        f"#define RBFNET_ACROSS {int(rom.across_mach)}\n",
        f"#define RBFNET_MACH_LO {float(lo_m)!r}\n#define RBFNET_MACH_HI {float(hi_m)!r}\n",
        f"#define RBFNET_MACH_TOL {float(max(0.05 * (hi_m - lo_m), 0.01))!r}\n",
        f"#define RBFNET_MAX_D {max_d}\n#define RBFNET_MAX_K {max_k}\n#define RBFNET_MAX_M {max_m}\n",
        f"#define RBFNET_MAX_P {max_p}\n#define RBFNET_MAX_LAGS {max_n}\n",
    ]
    table = "static const rbfnet_rom RBFNET_ROMS[RBFNET_N_ROM] = {\n" + ",\n".join(structs) + "\n};\n"
    text = "".join(head) + "".join(lines) + table
    guid = _guid(text)
    comment = "/* written by rbfnet.fmu: the ROM's weights and settings (see fmu.c) */\n"
    return comment + f'#define RBFNET_GUID "{guid}"\n' + text, guid


def _guid(*parts: str) -> str:
    """A GUID that names this ROM's constants: the same ROM exports with the same GUID."""
    digest = hashlib.sha256("".join(parts).encode()).digest()
    return "{" + str(uuid.UUID(bytes=digest[:16])) + "}"


def sources(rom) -> tuple[dict[str, str], str]:
    """The C files of ``rom``'s step (name -> text: ``fmu.c`` and what it includes) and the GUID
    that names its constants (:func:`model_header`).

    Raises:
        ValueError: weights that are not finite, an input set the C does not know, a ROM across
            Mach numbers with a physics model's states (:func:`model_header`).
    """
    header, guid = model_header(rom)
    files = {
        "fmu.c": SOURCE.read_text(),
        "kernel.c": KERNEL.read_text(),
        "chain.c": CHAIN.read_text(),
        "formulas.h": formulas_header(),
        "model.h": header,
    }
    return files, guid


def step_library(rom) -> ctypes.CDLL | None:
    """``rom``'s step compiled (``fmu.c`` with its ``model.h``), its stepper entry points typed;
    None where it does not build: RBFNET_KERNEL=0, no C compiler, a ROM the C does not carry
    (:func:`sources`), or a compiler error. The caller then runs the NumPy step."""
    if os.environ.get("RBFNET_KERNEL", "1") == "0":
        return None
    cc = kernel.compiler()
    if cc is None:
        return None
    try:
        files, _ = sources(rom)
        lib = ctypes.CDLL(str(kernel.build("stepper", files, "fmu.c", cc, FLAGS)))
    except (ValueError, OSError):
        return None
    vp = ctypes.c_void_p  # raw addresses: no conversion a step
    lib.rbfnet_stepper_size.restype = ctypes.c_size_t
    lib.rbfnet_stepper_size.argtypes = []
    lib.rbfnet_stepper_reset.restype = None
    lib.rbfnet_stepper_reset.argtypes = [vp, ctypes.c_double, vp]
    lib.rbfnet_stepper_step.restype = ctypes.c_int
    lib.rbfnet_stepper_step.argtypes = [vp, vp, vp]
    return lib
