"""The exported NMPC step as an FMI 2.0 co-simulation FMU, and an FMU behind truckcool's loop.

:func:`build_nmpc_fmu` adds the FMI wrapper (``templates/fmu_nmpc.c``, FMI 2.0 headers from
the standard, 2-clause BSD, vendored in ``vendor/fmi2``) to an exported package
(:mod:`.nmpc_c`), builds the Linux x86-64 binary with the package's Makefile and zips it with
its ``modelDescription.xml`` into ``truckcool_nmpc.fmu``. :class:`FMUController` runs any such
FMU through FMPy as a :class:`~truckcool.control.base.Controller`, so truckcool's simulator
closes the loop around it.

Variable layout (value references): ``x_<state>`` 1..5, the preview ``d_<channel>_<r>`` for
r = 0..preview_s-1 seconds ahead at ``VR_D + 5 r + channel`` (r = 0 is the current
disturbance), outputs ``n_fan_rpm``, ``n_pump_rpm`` (Real) and ``status`` (Integer).
"""

from __future__ import annotations

import hashlib
import shutil
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape

import numpy as np

from truckcool.control.base import DISTURBANCE_NAMES, Command, Controller, Measurement
from truckcool.export.nmpc_c import ExportInfo, _package_dir, build
from truckcool.fileio import atomic_path, write_text
from truckcool.thermal.circuit import STATE_NAMES

MODEL_IDENTIFIER = "truckcool_nmpc"
VR_X, VR_D = 1, 11
VR_N_FAN, VR_N_PUMP, VR_STATUS = 10001, 10002, 10003
PLATFORM = "linux64"


def input_names(preview_s: int) -> list[tuple[int, str, str]]:
    """(value reference, name, description) of every input, in value-reference order.

    Parameters
    ----------
    preview_s : int
        Preview rows of the FMU (one per second ahead, row 0 the current disturbance).

    Returns
    -------
    list of tuple of (int, str, str)
        The measured states ``x_<state>`` (value references from ``VR_X``), then the
        disturbances ``d_<channel>_<r>`` at ``VR_D + 5 r + channel``.
    """
    out = [(VR_X + i, f"x_{n}", f"measured state {n}") for i, n in enumerate(STATE_NAMES)]
    for r in range(preview_s):
        for ch, n in enumerate(DISTURBANCE_NAMES):
            when = "now" if r == 0 else f"{r} s ahead"
            out.append((VR_D + 5 * r + ch, f"d_{n}_{r}", f"disturbance {n}, {when}"))
    return out


@dataclass(frozen=True)
class Variable:
    """One scalar variable of a modelDescription.xml."""

    vr: int
    name: str
    causality: str  # input, output, parameter
    description: str
    kind: str = "Real"
    start: float | None = 0.0
    variability: str = "continuous"  # of outputs; sampled ones are "discrete"


def model_description(model_identifier: str, guid: str, description: str,
                      variables: list[Variable], step_size_s: float) -> str:
    """The FMI 2.0 co-simulation modelDescription.xml of ``variables`` (outputs calculated).

    Parameters
    ----------
    model_identifier : str
        The model name and co-simulation model identifier (the binary's file name).
    guid : str
        The FMU's GUID (:func:`guid_of`).
    description : str
        The model description (XML-escaped here).
    variables : list of Variable
        The scalar variables; outputs are listed in ``Outputs`` and ``InitialUnknowns``.
    step_size_s : float
        The DefaultExperiment step size, s.

    Returns
    -------
    str
        The XML text.
    """
    rows = []
    for v in variables:
        if v.causality == "output":
            attrs = f'variability="{v.variability}" initial="calculated"'
            typ = f"<{v.kind}/>"
        elif v.causality == "parameter":
            attrs = 'variability="fixed" initial="exact"'
            typ = f'<{v.kind} start="{v.start!r}"/>'
        else:
            attrs = 'variability="continuous"'
            typ = f'<{v.kind} start="{v.start!r}"/>'
        rows.append(f'  <ScalarVariable name="{v.name}" valueReference="{v.vr}" '
                    f'causality="{v.causality}" {attrs} description="{escape(v.description)}">'
                    f'{typ}</ScalarVariable>')
    outputs = "\n".join(f'      <Unknown index="{i + 1}"/>' for i, v in enumerate(variables)
                        if v.causality == "output")
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{model_identifier}" guid="{guid}"
  description="{escape(description)}"
  generationTool="truckcool export" variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{model_identifier}" canHandleVariableCommunicationStepSize="true"
    canNotUseMemoryManagementFunctions="false"/>
  <DefaultExperiment startTime="0" stepSize="{step_size_s:g}"/>
  <ModelVariables>
{chr(10).join(rows)}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{outputs}
    </Outputs>
    <InitialUnknowns>
{outputs}
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def write_fmu(target: Path, xml: str, model_identifier: str, binary: Path,
              sources: list[tuple[Path, str]]) -> Path:
    """Zip an FMU: modelDescription.xml, the Linux x86-64 binary, ``(file, name)`` sources.

    Parameters
    ----------
    target : pathlib.Path
        The FMU file, written atomically (:func:`truckcool.fileio.atomic_path`).
    xml : str
        The modelDescription.xml text (:func:`model_description`).
    model_identifier : str
        The binary is stored as ``binaries/linux64/<model_identifier>.so``.
    binary : pathlib.Path
        The built shared library.
    sources : list of tuple of (pathlib.Path, str)
        ``(file, name)``: each file stored as ``sources/<name>``.

    Returns
    -------
    pathlib.Path
        ``target``.
    """
    with atomic_path(target) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", xml)
        z.write(binary, f"binaries/{PLATFORM}/{model_identifier}.so")
        for f, name in sources:
            z.write(f, f"sources/{name}")
    return target


def guid_of(*files: Path) -> str:
    """A GUID from the content of the files the binary is built from.

    Parameters
    ----------
    *files : pathlib.Path
        The files, hashed in the order given.

    Returns
    -------
    str
        ``{8-4-4-4-12}`` hex digits of their SHA-256, braces included.
    """
    h = hashlib.sha256()
    for f in files:
        h.update(Path(f).read_bytes())
    d = h.hexdigest()
    return "{" + f"{d[:8]}-{d[8:12]}-{d[12:16]}-{d[16:20]}-{d[20:32]}" + "}"


def _nmpc_variables(preview_s: int) -> list[Variable]:
    out = [Variable(vr, name, "input", desc) for vr, name, desc in input_names(preview_s)]
    return out + [
        Variable(VR_N_FAN, "n_fan_rpm", "output", "radiator fan speed command, rpm",
                 variability="discrete"),
        Variable(VR_N_PUMP, "n_pump_rpm", "output", "coolant pump speed command, rpm",
                 variability="discrete"),
        Variable(VR_STATUS, "status", "output", "0 solved, 1 iteration limit, 2 shifted plan, "
                 "3 safe command", "Integer", variability="discrete")]


def build_nmpc_fmu(info: ExportInfo, fmu_path=None) -> Path:
    """Build the FMI 2.0 co-simulation FMU of an exported package; return its path.

    Parameters
    ----------
    info : ExportInfo
        An export of :func:`truckcool.export.nmpc_c.export_nmpc`.
    fmu_path : path, optional
        Where to write the FMU (default ``<export>/truckcool_nmpc.fmu``).

    Returns
    -------
    pathlib.Path
        The FMU written.

    Raises
    ------
    truckcool.export.nmpc_c.BuildError
        make failed or is missing (:func:`truckcool.export.nmpc_c.build`).
    """
    out = Path(info.out_dir)
    fmu_dir = out / "fmu"
    (fmu_dir / "fmi2").mkdir(parents=True, exist_ok=True)
    pkg = _package_dir()
    for h in (pkg / "vendor" / "fmi2").iterdir():
        if h.suffix == ".h":
            shutil.copyfile(h, fmu_dir / "fmi2" / h.name)
    shutil.copyfile(pkg / "templates" / "fmu_nmpc.c", fmu_dir / "fmu_nmpc.c")
    guid = guid_of(*(out / n for n in ("tc_nmpc_casadi.c", "tc_nmpc_data.c", "tc_nmpc.c")),
                   fmu_dir / "fmu_nmpc.c")
    write_text(fmu_dir / "fmu_vr.h", f"""/* fmu_vr.h -- value references of the FMU (generated). */
#define FMU_GUID "{guid}"
#define VR_X {VR_X}
#define VR_D {VR_D}
#define VR_N_FAN {VR_N_FAN}
#define VR_N_PUMP {VR_N_PUMP}
#define VR_STATUS {VR_STATUS}
""")
    build(out, "fmu")
    target = Path(fmu_path) if fmu_path is not None else out / f"{MODEL_IDENTIFIER}.fmu"
    binary = fmu_dir / "binaries" / PLATFORM / f"{MODEL_IDENTIFIER}.so"
    files = (sorted(out.glob("*.[ch]")) + sorted((out / "daqp").rglob("*.[ch]"))
             + sorted(fmu_dir.rglob("*.[ch]")) + [out / "Makefile"])
    xml = model_description(MODEL_IDENTIFIER, guid, "truckcool NMPC of radiator fan and coolant "
                            f"pump, sample time {info.structure[0]:g} s",
                            _nmpc_variables(info.preview_s), info.structure[0])
    return write_fmu(target, xml, MODEL_IDENTIFIER, binary,
                     [(f, str(f.relative_to(out))) for f in files])


class FMUController(Controller):
    """A controller FMU of :func:`build_nmpc_fmu` run through FMPy, one doStep per sample.

    Parameters
    ----------
    fmu_path : path
        The FMU.
    sample_time_s : float
        Its sample time (the FMU's DefaultExperiment stepSize).
    preview_s : int
        Preview rows it takes.
    """

    name = "nmpc-fmu"

    def __init__(self, fmu_path, sample_time_s: float, preview_s: int):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.fmu_path = Path(fmu_path)
        self.sample_time_s = float(sample_time_s)
        self.preview_s = int(preview_s)
        md = read_model_description(str(self.fmu_path))
        self._unzipped = extract(str(self.fmu_path))
        self._slave = FMU2Slave(guid=md.guid, unzipDirectory=self._unzipped,
                                modelIdentifier=md.coSimulation.modelIdentifier,
                                instanceName="nmpc")
        self._slave.instantiate()
        self._vr_in = [vr for vr, _, _ in input_names(self.preview_s)]
        self._started = False
        self.statuses: list[int] = []

    def reset(self) -> None:
        """Reset the FMU (a new run starts at t = 0)."""
        if self._started:
            self._slave.reset()
        self._slave.setupExperiment(startTime=0.0)
        self._slave.enterInitializationMode()
        self._slave.exitInitializationMode()
        self._started = True
        self.statuses = []
        self._t_s = 0.0

    def step(self, meas: Measurement) -> Command:
        """Set the inputs at this sample, read the command, advance the FMU by one sample."""
        preview = np.asarray(meas.preview, float)
        if preview.shape[0] < self.preview_s:  # hold the last row, as at the end of a cycle
            preview = np.vstack([preview, np.repeat(preview[-1:], self.preview_s
                                                    - preview.shape[0], axis=0)])
        values = np.concatenate([np.asarray(meas.x, float), preview[:self.preview_s].ravel()])
        self._slave.setReal(self._vr_in, list(values))
        n_fan, n_pump = self._slave.getReal([VR_N_FAN, VR_N_PUMP])
        self.statuses.append(int(self._slave.getInteger([VR_STATUS])[0]))
        self._slave.doStep(currentCommunicationPoint=meas.t_s,
                           communicationStepSize=self.sample_time_s)
        return Command(float(n_fan), float(n_pump))

    def diagnostics(self) -> dict[str, Any]:
        """Samples by FMU status."""
        counts = np.bincount(np.asarray(self.statuses, int), minlength=4)
        return {f"nmpc_fmu_status_{i}": int(c) for i, c in enumerate(counts)}

    def close(self) -> None:
        """Terminate and free the FMU instance and remove its extracted files."""
        self._slave.terminate()
        self._slave.freeInstance()
        shutil.rmtree(self._unzipped, ignore_errors=True)
