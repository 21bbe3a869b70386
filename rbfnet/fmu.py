"""Export a trained ROM as an FMI 2.0 co-simulation FMU: native code, no Python in the host.

An FMU (Functional Mock-up Unit) is how simulation tools exchange models: Simulink, Dymola,
OpenModelica, FMPy and many flight and multibody simulators load one and call it once per
communication step. :func:`to_fmu` writes ``NAME.fmu``, a zip of

* ``modelDescription.xml``: the variables, their SI units, the ROM step as the default step;
* ``sources/``: ``fmu.c`` (the FMI functions), ``kernel.c`` (the one-step map and the steady
  start, the same C the free-run kernel compiles), ``formulas.h`` (the input sets, the input
  memory and the time bases, generated from their Python lines: :func:`formulas_header`) and
  ``model.h`` (this ROM's weights, normalisers and flight condition, every float64 written so that
  it reads back exactly; for a ROM with a physics model's states, ``model.states``, the constants
  of that model's causal chain, which ``fmu.c`` runs beside the map: :mod:`rbfnet.chain` in C);
* ``binaries/<platform>/NAME.so`` (``.dylib`` on macOS): those sources compiled with the system C
  compiler (``$CC``, else ``cc``), without ``-ffast-math``, so that the FMU computes what
  :meth:`rbfnet.rom.ROM.predict` computes, to rounding.

Variables (SI units, radians; ``p`` outputs named as the ROM's, e.g. CN and Cm):

==================  ==========  ==========================================================
name                causality   meaning
==================  ==========  ==========================================================
``theta``           input       pitch angle, rad (and ``theta_dot`` rad/s)
``h``               input       plunge displacement, m, up (and ``h_dot`` m/s)
``theta_ddot``      input       rad/s^2, and ``h_ddot`` m/s^2: only for the effective input
                                set, whose alpha_e rate needs them, or with model.states
``CN``, ``Cm``...   output      the loads at the current instant
``out_of_range``    output      Boolean: the motion is outside the training range (by more
                                than 5 % of a channel's span, as ``ROM.predict`` flags it)
``CN_trim``...      parameter   trim loads for the first instant, used when
                                ``start_from_trim`` is true (else the map's steady state)
``mach``            parameter   a ROM across Mach numbers (``ROM.across_mach``) only: the
                                free-stream Mach number, fixed at initialisation (default
                                the reference's); a warning outside the trained range
``rom_step``        calc. par.  with ``mach``: the ROM step at that Mach number (s), which
                                communication steps must be whole multiples of
==================  ==========  ==========================================================

Semantics (the master's loop): at each communication point set the motion there, read the loads
there, then ``fmi2DoStep(t, H)``, with ``H`` a whole number of ROM steps (refused otherwise, with a
message naming the ROM step). With the map's default ``lead = 1`` the loads at an instant depend on
the motion at that instant (direct feedthrough, declared in ``ModelStructure``): they are computed
when read, and ``fmi2DoStep`` commits them to the lag buffers. A ROM with ``lead = 0`` (the
paper's Eq. 4) depends on the past only. Inside a step longer than one ROM step the motion follows
the input derivatives the master set (``canInterpolateInputs``), else it is held. FMU states can be
saved, restored and serialised (a simulator iterating a step rolls back with them).

A master that reads the outputs after ``fmi2DoStep`` and before it sets the next inputs (FMPy's
``simulate_fmu`` does) reads, for a lead-1 ROM, the loads of the new instant with the motion of the
previous one; the committed run is not affected (``tests/test_fmu.py`` measures both).
"""

from __future__ import annotations

import datetime
import hashlib
import io
import os
import platform
import re
import shutil
import struct
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np

from . import _version, chain, similarity
from . import inputs as inp
from .atomic import write_bytes
from .ccode import formulas_header
from .inputs import memory_gains
from .rom import ROM
from .similarity import TIME_BASE_CODES

__all__ = ["to_fmu", "fmpy_instance", "motion_names", "platform_folder", "compiler", "MOTION"]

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


def platform_folder() -> tuple[str, str]:
    """FMI 2.0's binaries folder of this platform and its shared-library suffix (linux64, .so)."""
    bits = struct.calcsize("P") * 8
    system = platform.system()
    if system == "Linux":
        return f"linux{bits}", ".so"
    if system == "Darwin":
        return f"darwin{bits}", ".dylib"
    if system == "Windows":
        return f"win{bits}", ".dll"
    raise OSError(f"FMI 2.0 names no binaries folder for {system}")


def compiler() -> str | None:
    """The C compiler the FMU is built with: ``$CC``, else ``cc`` or ``gcc`` on the path."""
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def _identifier(stem: str) -> str:
    """A C identifier from a file name (the FMU's modelIdentifier names its binary)."""
    ident = re.sub(r"\W", "_", stem, flags=re.ASCII) or "rom"
    return ident if not ident[0].isdigit() else "rom_" + ident


def motion_names(rom: ROM) -> tuple[str, ...]:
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


def model_header(rom: ROM) -> tuple[str, str]:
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
            "bl": chain.step_module(r.states, c, r.dt_s).constants() if r.states is not None else np.zeros(0),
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
                    f"{int(r.states is not None)}, rom{i}_bl",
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


def model_description(rom: ROM, identifier: str, guid: str) -> str:
    """``modelDescription.xml`` (FMI 2.0, co-simulation) of ``rom``."""
    n_motion = len(motion_names(rom))
    motion = MOTION[:n_motion]
    outputs = list(rom.outputs)
    variables, index = [], 0

    def var(name, vr, causality, variability, desc, typ, initial=None):
        nonlocal index
        index += 1
        attrs = f'name="{escape(name)}" valueReference="{vr}" causality="{causality}" variability="{variability}"'
        if initial:
            attrs += f' initial="{initial}"'
        variables.append(
            f'    <ScalarVariable {attrs} description="{escape(desc)}">\n      {typ}\n    </ScalarVariable>'
        )
        return index

    inputs = [
        var(nm, i, "input", "continuous", d, f'<Real unit="{u}" start="0"/>') for i, (nm, u, d) in enumerate(motion)
    ]
    loads = [
        var(o, n_motion + q, "output", "continuous", f"{o} at the current instant", "<Real/>", "calculated")
        for q, o in enumerate(outputs)
    ]
    trims = [
        var(
            f"{o}_trim",
            n_motion + len(outputs) + q,
            "parameter",
            "fixed",
            f"{o} at the first instant when start_from_trim",
            '<Real start="0"/>',
            "exact",
        )
        for q, o in enumerate(outputs)
    ]
    flag = var(
        "out_of_range",
        0,
        "output",
        "discrete",
        "the motion is outside the training range (loads extrapolated)",
        "<Boolean/>",
        "calculated",
    )
    use_trim = var(
        "start_from_trim",
        1,
        "parameter",
        "fixed",
        "start from the trim loads instead of the steady state",
        '<Boolean start="false"/>',
        "exact",
    )
    across = []  # a ROM across Mach numbers: the Mach number, and the ROM step it sets
    if rom.across_mach:
        lo, hi = rom.mach_range() or (rom.condition.mach, rom.condition.mach)
        vr = n_motion + 2 * len(outputs)
        across.append(
            var(
                "mach",
                vr,
                "parameter",
                "fixed",
                f"free-stream Mach number (trained M = {lo:g} ... {hi:g}; V = M a, a = "
                f"{rom.condition.speed_of_sound_mps:g} m/s)",
                f'<Real start="{float(rom.condition.mach)!r}"/>',
                "exact",
            )
        )
        across.append(
            var(
                "rom_step",
                vr + 1,
                "calculatedParameter",
                "fixed",
                f"the ROM step at this Mach number ({rom.time_base} time base): communication steps are whole "
                "multiples of it",
                '<Real unit="s"/>',
                "calculated",
            )
        )
    feed = " ".join(map(str, inputs))
    load_deps = feed if rom.net.lead == 1 else ""
    out_rows = [f'      <Unknown index="{i}" dependencies="{load_deps}"/>' for i in loads]
    out_rows.append(f'      <Unknown index="{flag}" dependencies="{feed}"/>')
    init_deps = " ".join(map(str, [*inputs, *trims, use_trim, *across[:1]]))
    init_rows = [f'      <Unknown index="{i}" dependencies="{init_deps}"/>' for i in loads]
    init_rows.append(f'      <Unknown index="{flag}" dependencies="{" ".join(map(str, [*inputs, *across[:1]]))}"/>')
    init_rows += [f'      <Unknown index="{i}" dependencies="{across[0]}"/>' for i in across[1:]]
    units = sorted({u for _, u, _ in motion} | ({"s"} if across else set()))
    unit_xml = "\n".join(f'    <Unit name="{u}">\n      <BaseUnit {_base_unit(u)}/>\n    </Unit>' for u in units)
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    desc = (
        f"rbfnet ROM of {', '.join(outputs)} ({rom.inputs} inputs, {rom.net.n_lags} lags, "
        f"{rom.net.rbf.centers.shape[0]} centres{', fused' if rom.secondary is not None else ''}) at "
        f"M = {rom.condition.mach:g}, V = {rom.condition.velocity_mps:g} m/s, c = {rom.condition.chord_m:g} m"
    )
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{escape(identifier)}" guid="{guid}" description="{escape(desc)}"
  generationTool="rbfnet {_version.__version__}" generationDateAndTime="{now}" variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{identifier}" canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="true" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="fmu.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
{unit_xml}
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors: bad calls, a diverged prediction"/>
    <Category name="logStatusWarning" description="the motion left the training range"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stepSize="{float(rom.dt_s)!r}"/>
  <ModelVariables>
{chr(10).join(variables)}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{chr(10).join(out_rows)}
    </Outputs>
    <InitialUnknowns>
{chr(10).join(init_rows)}
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def _base_unit(unit: str) -> str:
    """FMI 2.0 BaseUnit exponents of the motion units."""
    return {
        "rad": 'rad="1"',
        "s": 's="1"',
        "rad/s": 'rad="1" s="-1"',
        "rad/s2": 'rad="1" s="-2"',
        "m": 'm="1"',
        "m/s": 'm="1" s="-1"',
        "m/s2": 'm="1" s="-2"',
    }[unit]


def build_binary(sources: Path, identifier: str, out_dir: Path, cc: str | None = None) -> Path:
    """Compile ``sources/fmu.c`` into ``out_dir/<identifier><suffix>``; OSError with the
    compiler's message if it fails or there is no compiler."""
    cc = cc or compiler()
    if cc is None:
        raise OSError("no C compiler to build the FMU's binary (set $CC or install gcc)")
    _, suffix = platform_folder()
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{identifier}{suffix}"
    cmd = [cc, *FLAGS, f"-I{sources}", "-o", str(target), str(sources / "fmu.c"), "-lm"]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise OSError(f"{cc} could not build the FMU: {exc}") from None
    if proc.returncode != 0:
        raise OSError(f"{cc} failed to build the FMU: {proc.stderr.strip()[:800]}")
    return target


def to_fmu(rom: ROM, path: str | os.PathLike, cc: str | None = None) -> Path:
    """Write ``rom`` (plain or fused) as an FMI 2.0 co-simulation FMU at ``path`` (``.fmu``).

    The modelIdentifier (and the binary's name) is the file's stem made a C identifier. Built with
    ``cc`` (default :func:`compiler`); written atomically, nothing when the build fails.

    Raises:
        OSError: no C compiler, or it failed (its message).
        ValueError: weights that are not finite, an input set the FMU does not know.
    """
    path = Path(path)
    identifier = _identifier(path.stem)
    header, guid = model_header(rom)
    folder, _ = platform_folder()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        src = root / "sources"
        src.mkdir()
        shutil.copyfile(SOURCE, src / "fmu.c")
        shutil.copyfile(KERNEL, src / "kernel.c")
        shutil.copyfile(CHAIN, src / "chain.c")
        (src / "formulas.h").write_text(formulas_header())
        (src / "model.h").write_text(header)
        (root / "modelDescription.xml").write_text(model_description(rom, identifier, guid))
        build_binary(src, identifier, root / "binaries" / folder, cc)
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
            for f in sorted(root.rglob("*")):
                if f.is_file():
                    z.write(f, f.relative_to(root).as_posix())
    return write_bytes(path, buf.getvalue())


def fmpy_instance(path: str | os.PathLike, motion0, trim=None, mach: float | None = None):
    """The FMU at ``path`` instantiated through FMPy's FMI 2.0 API (``pip install fmpy``) and
    initialised at the motion state ``motion0`` ((6,): theta rad, theta_dot rad/s, h m, h_dot m/s,
    theta_ddot rad/s^2, h_ddot m/s^2; the ones the FMU takes are set), from the trim loads
    ``trim`` ((p,)) if given, else steady flow, at the Mach number ``mach`` (a ROM across Mach
    numbers; default its reference Mach number): for hosts written in Python (the tests,
    ``examples/flight_loop.py``, ``benchmarks/bench_fmu.py``).

    Returns:
        (instance, the motion inputs' value references, the loads' value references, every
        variable's value reference by name). The master loop: ``setReal`` the motion, ``getReal``
        the loads, ``doStep``.
    """
    from fmpy import extract, read_model_description  # optional: the dev extra
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    refs = {v.name: v.valueReference for v in md.modelVariables}
    ins = [refs[n] for n, _, _ in MOTION if n in refs]
    loads = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=md.coSimulation.modelIdentifier)
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    if mach is not None:
        if "mach" not in refs:
            raise ValueError("this FMU holds one flight condition (its ROM has no Mach input across Mach numbers)")
        slave.setReal([refs["mach"]], [float(mach)])
    slave.setReal(ins, [float(v) for v in list(motion0)[: len(ins)]])
    if trim is not None:
        trims = [refs[f"{v.name}_trim"] for v in md.modelVariables if f"{v.name}_trim" in refs]
        slave.setReal(trims, [float(v) for v in trim])
        slave.setBoolean([refs["start_from_trim"]], [True])
    slave.exitInitializationMode()
    return slave, ins, loads, refs
