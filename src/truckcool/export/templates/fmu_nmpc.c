/*
 * fmu_nmpc.c -- FMI 2.0 co-simulation wrapper of the exported NMPC step (tc_nmpc.h).
 *
 * Variables (value references; fmu_vr.h, generated, and modelDescription.xml):
 *   inputs   x[5]          measured state, degC
 *            d[5]          current disturbances (row 0 of the preview)
 *            preview[r][5] disturbances r = 1..TC_NMPC_PREVIEW_S-1 seconds ahead
 *   outputs  n_fan_rpm, n_pump_rpm (Real), status (Integer, TC_NMPC_*)
 * Timing: the controller samples at t_start + k TC_NMPC_TS_S. At a sample instant the command
 * is computed from the inputs set so far, on the first fmi2GetReal/GetInteger of an output
 * or at fmi2DoStep, whichever comes first (outputs depend directly on the inputs), and held
 * until the next sample. Communication points must include every sample instant. The last
 * command (rate limits) is the FMU's own previous output, the lower speed limits at start.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "tc_nmpc.h"
#include "fmu_vr.h"

typedef struct {
    tc_nmpc_workspace ws;
    fmi2CallbackFunctions cb;
    fmi2String name;
    double t, t_sample;
    int pending;
    double x[TC_NMPC_NX];
    double preview[TC_NMPC_PREVIEW_S * TC_NMPC_ND];  /* row 0 = d */
    double last[2], cmd[2];
    int status;
} Instance;

static void compute(Instance *m) {
    tc_nmpc_info info;
    int status = tc_nmpc_step(&m->ws, m->x, m->preview, m->preview, TC_NMPC_PREVIEW_S,
                              m->last, m->cmd, &info);
    m->status = status;
    m->last[0] = m->cmd[0];
    m->last[1] = m->cmd[1];
    m->pending = 0;
}

static double *input_slot(Instance *m, fmi2ValueReference vr) {
    if (vr >= VR_X && vr < VR_X + TC_NMPC_NX) return &m->x[vr - VR_X];
    if (vr >= VR_D && vr < VR_D + TC_NMPC_PREVIEW_S * TC_NMPC_ND) return &m->preview[vr - VR_D];
    return NULL;
}

static fmi2Status bad(Instance *m, const char *what, fmi2ValueReference vr) {
    if (m->cb.logger != NULL)
        m->cb.logger(m->cb.componentEnvironment, m->name, fmi2Error, "error",
                     "%s: unknown value reference %u", what, (unsigned)vr);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String location, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    Instance *m;
    (void)location; (void)visible; (void)logging;
    if (cb == NULL || cb->allocateMemory == NULL || type != fmi2CoSimulation) return NULL;
    if (guid == NULL || strcmp(guid, FMU_GUID) != 0) {
        if (cb->logger != NULL)
            cb->logger(cb->componentEnvironment, name, fmi2Error, "error", "wrong GUID");
        return NULL;
    }
    m = (Instance *)cb->allocateMemory(1, sizeof(Instance));
    if (m == NULL) return NULL;
    m->cb = *cb;
    m->name = name;
    if (tc_nmpc_init(&m->ws, NULL) != 0) {
        cb->freeMemory(m);
        return NULL;
    }
    m->last[0] = m->ws.s.lb_rpm[0];
    m->last[1] = m->ws.s.lb_rpm[1];
    m->cmd[0] = m->last[0];
    m->cmd[1] = m->last[1];
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (m != NULL) m->cb.freeMemory(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_on, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stop_on, fmi2Real t_stop) {
    Instance *m = (Instance *)c;
    (void)tol_on; (void)tol; (void)stop_on; (void)t_stop;
    m->t = m->t_sample = t0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ((Instance *)c)->pending = 1;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *m = (Instance *)c;
    tc_nmpc_reset(&m->ws);
    m->last[0] = m->cmd[0] = m->ws.s.lb_rpm[0];
    m->last[1] = m->cmd[1] = m->ws.s.lb_rpm[1];
    m->t = m->t_sample = 0.0;
    m->pending = 0;
    m->status = 0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Instance *m = (Instance *)c;
    size_t i;
    for (i = 0; i < n; ++i) {
        double *slot;
        if (vr[i] == VR_N_FAN || vr[i] == VR_N_PUMP) {
            if (m->pending) compute(m);
            v[i] = m->cmd[vr[i] - VR_N_FAN];
        } else if ((slot = input_slot(m, vr[i])) != NULL) {
            v[i] = *slot;
        } else {
            return bad(m, "fmi2GetReal", vr[i]);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) {
    Instance *m = (Instance *)c;
    size_t i;
    for (i = 0; i < n; ++i) {
        if (vr[i] != VR_STATUS) return bad(m, "fmi2GetInteger", vr[i]);
        if (m->pending) compute(m);
        v[i] = m->status;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) {
    (void)v;
    return n ? bad((Instance *)c, "fmi2GetBoolean", vr[0]) : fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[]) {
    (void)v;
    return n ? bad((Instance *)c, "fmi2GetString", vr[0]) : fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Instance *m = (Instance *)c;
    size_t i;
    for (i = 0; i < n; ++i) {
        double *slot = input_slot(m, vr[i]);
        if (slot == NULL) return bad(m, "fmi2SetReal", vr[i]);
        *slot = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    (void)v;
    return n ? bad((Instance *)c, "fmi2SetInteger", vr[0]) : fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) {
    (void)v;
    return n ? bad((Instance *)c, "fmi2SetBoolean", vr[0]) : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) {
    (void)v;
    return n ? bad((Instance *)c, "fmi2SetString", vr[0]) : fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s; (void)n;
    return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)c; (void)s; (void)b; (void)n;
    return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    (void)c; (void)b; (void)n; (void)s;
    return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)order; (void)v;
    return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[], fmi2Real v[]) {
    size_t i;
    (void)c; (void)vr; (void)order;
    for (i = 0; i < n; ++i) v[i] = 0.0;  /* piecewise-constant outputs */
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Instance *m = (Instance *)c;
    double next;
    (void)no_prior;
    if (m->pending) compute(m);
    m->t = t + h;
    next = m->t_sample + TC_NMPC_TS_S;
    if (m->t >= next - 1e-9 * fmax(1.0, fabs(next))) {
        m->t_sample = next;
        m->pending = 1;
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    Instance *m = (Instance *)c;
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = m->t;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
