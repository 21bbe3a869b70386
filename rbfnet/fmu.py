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
import io
import os
import platform
import re
import shutil
import struct
import subprocess
import tempfile
import zipfile
from pathlib import Path
from xml.sax.saxutils import escape

from . import _version, native
from .atomic import write_bytes
from .native import FLAGS, MOTION, motion_names
from .rom import ROM

__all__ = ["to_fmu", "fmpy_instance", "motion_names", "platform_folder", "compiler", "MOTION"]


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
    files, guid = native.sources(rom)
    folder, _ = platform_folder()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        src = root / "sources"
        src.mkdir()
        for name, text in files.items():
            (src / name).write_text(text)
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
