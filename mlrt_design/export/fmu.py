"""An FMI 2.0 co-simulation FMU around the exported C (the same sources, plus an FMI wrapper).

Fixed communication step = the sample time (canHandleVariableCommunicationStepSize = false).
Variables (value references in order): the raw sensor samples "raw.<axis>[j]" (j = 1 the oldest of
the period) and the reference "ref.<axis>" (inputs, discrete, held between steps); the phase
currents "currents[i]" [A], the applied wrench "wrench.<axis>" [N, N·m], "scale" and the
median-filtered "measured.<axis>" (outputs,
discrete); the parameter "controller" (1..4, M1..M4). A doStep from t to t + h runs one sample
with the inputs set at t (`mlrt_step` with the trial clock the FMU counts from the start, the
learning law's update after every trial's last sample); its outputs are the currents applied
over [t, t + h]. Exit from initialisation puts the controller at rest at the newest raw samples.
For the norm-optimal law the FMU carries its operators as resources/mlrt_learning.bin: fmi2Instantiate
allocates their buffer (one loop's, MLRT_LEARNING_BYTES) with the importer's allocator, exit from
initialisation reads the controller's loop into it (fmuResourceLocation: a file: URI, not
percent-decoded; a path with spaces or non-ASCII characters is not supported).

The wrapper (fmi2Instantiate … fmi2FreeInstance) holds no control arithmetic: it copies values
between FMI and `mlrt_step`. The state is allocated once in fmi2Instantiate with the importer's
allocator; the FMI headers (2-clause BSD) come from FMPy.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import string
import subprocess
import zipfile
from pathlib import Path
from xml.sax.saxutils import escape

from mlrt_design.errors import MlrtInputError
from mlrt_design.export.controller import ExportedController
from mlrt_design.export.csource import CFLAGS, SOURCE_FILES
from mlrt_design.export.learning import LEARNING_FILE

__all__ = ["write_fmu", "fmi_headers", "MODEL_IDENTIFIER"]

MODEL_IDENTIFIER = "mlrt_controller"
_FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")

WRAPPER = r"""/* fmu.c: FMI 2.0 co-simulation wrapper of the exported controller (bookkeeping only). */
#include <string.h>
#include "fmi2Functions.h"
#include "mlrt_controller.h"

#define N_RAW_IN (MLRT_N_AXES * MLRT_N_RAW)
#define VR_REF N_RAW_IN
#define VR_CURRENTS (VR_REF + MLRT_N_AXES)
#define VR_WRENCH (VR_CURRENTS + MLRT_N_PHASES)
#define VR_SCALE (VR_WRENCH + MLRT_N_AXES)
#define VR_MEASURED (VR_SCALE + 1)
#define N_REALS (VR_MEASURED + MLRT_N_AXES)
#define VR_CONTROLLER 0

typedef struct {
    mlrt_state state;
    mlrt_output out;
    casadi_real raw[N_RAW_IN];
    casadi_real ref[MLRT_N_AXES];
    fmi2Real reals[N_REALS];
    fmi2Integer controller;
    long k;
    int initialised;
    fmi2CallbackFunctions cb;
    char name[64];
$FMU_FIELDS} component;

static void logmsg(component *c, fmi2Status status, const char *msg) {
    if (c->cb.logger) c->cb.logger(c->cb.componentEnvironment, c->name, status, "error", "%s", msg);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    component *c;
    (void)visible; (void)logging;$FMU_LOCATION
    if (!cb || !cb->allocateMemory || !cb->freeMemory || type != fmi2CoSimulation) return NULL;
    if (!guid || strcmp(guid, "$GUID") != 0) return NULL;
    c = (component *)cb->allocateMemory(1, sizeof(component));
    if (!c) return NULL;
    memset(c, 0, sizeof(component));
    c->cb = *cb;
    if (name) strncpy(c->name, name, sizeof(c->name) - 1);
    c->controller = $CONTROLLER;
$FMU_INSTANTIATE    return c;
}

void fmi2FreeInstance(fmi2Component c) {
    component *m = (component *)c;
$FMU_FREE    if (m) m->cb.freeMemory(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop) {
    (void)c; (void)tol_defined; (void)tol; (void)start; (void)stop_defined; (void)stop;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    component *m = (component *)c;
    casadi_real y0[MLRT_N_AXES], u0[MLRT_N_AXES];
    int a;
    for (a = 0; a < MLRT_N_AXES; ++a) {
        y0[a] = m->raw[a * MLRT_N_RAW + MLRT_N_RAW - 1];
        u0[a] = 0;
    }
    if (mlrt_init(&m->state, (int)m->controller, y0, u0)) {
        logmsg(m, fmi2Error, "controller must be 1..4");
        return fmi2Error;
    }
$FMU_INIT    m->k = 0;
    m->initialised = 1;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c) {
    component *m = (component *)c;
    m->initialised = 0;
    m->k = 0;
    memset(m->reals, 0, sizeof(m->reals));
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    component *m = (component *)c;
    size_t i;
    for (i = 0; i < n; ++i) {
        if (vr[i] >= N_REALS) return fmi2Error;
        v[i] = m->reals[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    component *m = (component *)c;
    size_t i;
    for (i = 0; i < n; ++i) {
        if (vr[i] >= VR_CURRENTS) return fmi2Error;
        m->reals[vr[i]] = v[i];
        if (vr[i] < VR_REF) m->raw[vr[i]] = (casadi_real)v[i];
        else m->ref[vr[i] - VR_REF] = (casadi_real)v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    component *m = (component *)c;
    size_t i;
    for (i = 0; i < n; ++i) {
        if (vr[i] != VR_CONTROLLER) return fmi2Error;
        v[i] = m->controller;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    component *m = (component *)c;
    size_t i;
    for (i = 0; i < n; ++i) {
        if (vr[i] != VR_CONTROLLER || v[i] < 1 || v[i] > 4) return fmi2Error;
        m->controller = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    component *m = (component *)c;
    int i;
    (void)t; (void)no_set_prior;
    if (!m->initialised) return fmi2Error;
    if (h < 0.999999 * MLRT_SAMPLE_TIME || h > 1.000001 * MLRT_SAMPLE_TIME) {
        logmsg(m, fmi2Error, "the communication step must be the sample time");
        return fmi2Error;
    }
    if (mlrt_step(&m->state, m->k, m->raw, m->ref, &m->out)) return fmi2Error;
    for (i = 0; i < MLRT_N_PHASES; ++i) m->reals[VR_CURRENTS + i] = m->out.currents[i];
    for (i = 0; i < MLRT_N_AXES; ++i) m->reals[VR_WRENCH + i] = m->out.wrench[i];
    m->reals[VR_SCALE] = m->out.scale;
    for (i = 0; i < MLRT_N_AXES; ++i) m->reals[VR_MEASURED + i] = m->out.measured[i];
    if (m->k == MLRT_N_TRIAL - 1 && mlrt_trial_boundary(&m->state)) return fmi2Error;
    m->k = (m->k + 1) % MLRT_N_TRIAL;
    return fmi2OK;
}

/* not supported: everything else of the interface */
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s; (void)n; return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)c; (void)s; (void)b; (void)n; return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)c; (void)b; (void)n; (void)s; return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                        fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)order; (void)v; return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)order; (void)v; return fmi2Error;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
"""


_FMU_FIELDS = """    casadi_real *learning; /* norm-optimal operators, allocated in fmi2Instantiate */
    char resources[4096];   /* the resources folder (fmuResourceLocation, a file: URI) */
"""
_FMU_LOCATION = """
    if (!location) return NULL;"""
_FMU_INSTANTIATE = """    if (strncmp(location, "file://", 7) == 0) location += 7;
    if (strncmp(location, "localhost/", 10) == 0) location += 9;
    if (strlen(location) + strlen(MLRT_LEARNING_FILE) + 2 > sizeof(c->resources)) {
        cb->freeMemory(c);
        return NULL;
    }
    strcpy(c->resources, location);
    c->learning = (casadi_real *)cb->allocateMemory((size_t)MLRT_LEARNING_VALUES, sizeof(casadi_real));
    if (!c->learning) {
        cb->freeMemory(c);
        return NULL;
    }
"""
_FMU_FREE = """    if (m && m->learning) m->cb.freeMemory(m->learning);
"""
_FMU_INIT = """    if (m->state.learning) { /* M3, M4: this loop's operators from resources/ */
        char path[4096 + 32];
        size_t len = strlen(m->resources);
        strcpy(path, m->resources);
        if (len && path[len - 1] != '/') strcat(path, "/");
        strcat(path, MLRT_LEARNING_FILE);
        if (mlrt_load_learning(path, (int)m->controller, m->learning) || mlrt_set_learning(&m->state, m->learning)) {
            logmsg(m, fmi2Error, "cannot read the norm-optimal operators from resources/" MLRT_LEARNING_FILE);
            return fmi2Error;
        }
    }
"""


def _learning_parts(ctrl: ExportedController) -> dict[str, str]:
    """The norm-optimal law's parts of the wrapper: its operators from the FMU's resources folder
    (read at exit from initialisation, into memory allocated in fmi2Instantiate); empty for "pd"."""
    names = ("FMU_FIELDS", "FMU_LOCATION", "FMU_INSTANTIATE", "FMU_FREE", "FMU_INIT")
    if ctrl.learning_data is None:
        return {**dict.fromkeys(names, ""), "FMU_LOCATION": " (void)location;"}
    return {"FMU_FIELDS": _FMU_FIELDS, "FMU_LOCATION": _FMU_LOCATION, "FMU_INSTANTIATE": _FMU_INSTANTIATE,
            "FMU_FREE": _FMU_FREE, "FMU_INIT": _FMU_INIT}  # fmt: skip


def fmi_headers() -> Path:
    """The folder of FMPy's FMI 2.0 headers; `MlrtInputError` without FMPy."""
    try:
        import fmpy
    except ImportError:
        raise MlrtInputError("`--fmu` needs FMPy (pip install fmpy): it ships the FMI 2.0 headers") from None
    folder = Path(fmpy.__file__).parent / "c-code"
    if not all((folder / h).exists() for h in _FMI_HEADERS):
        raise MlrtInputError(f"`--fmu`: FMPy's FMI 2.0 headers are missing in {folder}")
    return folder


def _variables(ctrl: ExportedController) -> list[tuple[str, str, str, str]]:
    """(name, causality, unit, description) of the Real variables, in value-reference order."""
    unit = {"x": "m", "y": "m", "z": "m", "alpha": "rad", "beta": "rad", "gamma": "rad"}
    force = {"x": "N", "y": "N", "z": "N", "alpha": "N.m", "beta": "N.m", "gamma": "N.m"}
    out = []
    for a in ctrl.axes:
        for j in range(ctrl.n_raw):
            out.append(
                (
                    f"raw.{a}[{j + 1}]",
                    "input",
                    unit[a],
                    f"raw sensor sample {j + 1} of the period (1 oldest), {a}",
                )
            )
    out += [(f"ref.{a}", "input", unit[a], f"reference of {a} at the sample") for a in ctrl.axes]
    out += [(f"currents[{i + 1}]", "output", "A", f"phase current {i + 1}") for i in range(ctrl.n_phases)]
    out += [(f"wrench.{a}", "output", force[a], f"applied command s*u on {a}") for a in ctrl.axes]
    out += [("scale", "output", "1", "scale s of the current limit")]
    out += [(f"measured.{a}", "output", unit[a], f"median-filtered {a}") for a in ctrl.axes]
    return out


def _model_description(ctrl: ExportedController, guid: str, meta: dict) -> str:
    reals = _variables(ctrl)
    units = sorted({u for _, _, u, _ in reals})
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="2.0" modelName="{MODEL_IDENTIFIER}" guid="{guid}"',
        '  description="LPIDDC controller of the magnetically levitated rotary table (Xu, Zhang, Xu, '
        'Sensors 22 (2022) 4270), exported by mlrt-design"',
        f'  generationTool="mlrt-design {escape(str(meta.get("version", "")))}" '
        'variableNamingConvention="structured" numberOfEventIndicators="0">',
        f'  <CoSimulation modelIdentifier="{MODEL_IDENTIFIER}" canHandleVariableCommunicationStepSize="false"'
        ' canNotUseMemoryManagementFunctions="false">',
        "    <SourceFiles>",
        *(f'      <File name="{f}"/>' for f in (*SOURCE_FILES, "fmu.c")),
        "    </SourceFiles>",
        "  </CoSimulation>",
        "  <UnitDefinitions>",
        *(f'    <Unit name="{u}"/>' for u in units),
        "  </UnitDefinitions>",
        f'  <DefaultExperiment startTime="0" stepSize="{ctrl.sample_time!r}"/>',
        "  <ModelVariables>",
    ]
    for i, (name, causality, unit, desc) in enumerate(reals):
        initial = "" if causality == "input" else ' initial="exact"'
        lines += [
            f'    <ScalarVariable name="{escape(name)}" valueReference="{i}" causality="{causality}" '
            f'variability="discrete"{initial} description="{escape(desc)}">',
            f'      <Real unit="{unit}" start="0"/>',
            "    </ScalarVariable>",
        ]
    lines += [
        '    <ScalarVariable name="controller" valueReference="0" causality="parameter" variability="fixed"'
        ' initial="exact" description="1 PID (M1), 2 PIDDC (M2), 3 LPID (M3), 4 LPIDDC (M4)">',
        f'      <Integer start="{meta.get("controller", 4)}" min="1" max="4"/>',
        "    </ScalarVariable>",
        "  </ModelVariables>",
        "  <ModelStructure>",
        "    <Outputs>",
        *(
            f'      <Unknown index="{i + 1}" dependencies=""/>'
            for i, (_, causality, _, _) in enumerate(reals)
            if causality == "output"
        ),
        "    </Outputs>",
        "  </ModelStructure>",
        "</fmiModelDescription>",
        "",
    ]
    return "\n".join(lines)


def write_fmu(ctrl: ExportedController, sources: Path, target: Path, meta: dict) -> Path:
    """Build `target` (.fmu) from the sources already written in `sources` (`csource.write_sources`)."""
    headers = fmi_headers()
    sources = Path(sources)
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise MlrtInputError("`--fmu` needs a C compiler: set CC or install cc")
    guid = (
        "{"
        + hashlib.sha256(
            (sources / "mlrt_generated.c").read_bytes() + (sources / "mlrt_controller.h").read_bytes()
        ).hexdigest()[:32]
        + "}"
    )
    stage = target.parent / f".fmu-{target.stem}"
    shutil.rmtree(stage, ignore_errors=True)
    (stage / "sources").mkdir(parents=True)
    (stage / "binaries" / "linux64").mkdir(parents=True)
    for name in (*SOURCE_FILES, "mlrt_generated.h", "mlrt_controller.h"):
        shutil.copy2(sources / name, stage / "sources" / name)
    for name in _FMI_HEADERS:
        shutil.copy2(headers / name, stage / "sources" / name)
    values = {"GUID": guid, "CONTROLLER": meta.get("controller", 4), **_learning_parts(ctrl)}
    if ctrl.learning_data is not None:
        (stage / "resources").mkdir()
        shutil.copy2(sources / LEARNING_FILE, stage / "resources" / LEARNING_FILE)
    (stage / "sources" / "fmu.c").write_text(string.Template(WRAPPER).substitute(values))
    (stage / "modelDescription.xml").write_text(_model_description(ctrl, guid, meta))
    src = [str(stage / "sources" / f) for f in (*SOURCE_FILES, "fmu.c")]
    lib = stage / "binaries" / "linux64" / f"{MODEL_IDENTIFIER}.so"
    cmd = [cc, *CFLAGS, "-fPIC", "-shared", f"-I{stage / 'sources'}", *src, "-o", str(lib), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if proc.returncode:
        shutil.rmtree(stage, ignore_errors=True)
        raise MlrtInputError(f"the FMU did not build ({' '.join(cmd)}):\n{proc.stderr[-4000:]}")
    partial = target.with_name(f".{target.name}.partial")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
        for path in sorted(stage.rglob("*")):
            if path.is_file():
                z.write(path, path.relative_to(stage).as_posix())
    os.replace(partial, target)
    shutil.rmtree(stage, ignore_errors=True)
    return target
