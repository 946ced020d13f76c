/*
 * fmu_plant.c -- FMI 2.0 co-simulation wrapper of truckcool's plant (the MT cooling circuit),
 * built by truckcool.export.plant_fmu with the same machinery as the NMPC's FMU.
 *
 * Variables (value references in fmu_plant_data.h): inputs u[7] (Eq. 31 order), outputs the
 * states x[5] (degC), parameters x0[5] (initial state) and p[NP] (circuit parameters). doStep
 * over h advances ceil(h / PLANT_MAX_SUBSTEP_S) equal steps of the generated Rosenbrock step
 * with the inputs held (truckcool.thermal.Plant with max_substep_s = PLANT_MAX_SUBSTEP_S).
 */
#include <math.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_plant_data.h"

typedef struct {
    fmi2CallbackFunctions cb;
    fmi2String name;
    double x[PLANT_NX], x0[PLANT_NX], u[PLANT_NU], p[PLANT_NP], dt;
    const double *arg[PLANT_SZ_ARG];
    double *res[PLANT_SZ_RES];
    int iw[PLANT_SZ_IW];
    double w[PLANT_SZ_W];
} Instance;

static double *slot(Instance *m, fmi2ValueReference vr) {
    if (vr >= VR_X && vr < VR_X + PLANT_NX) return &m->x[vr - VR_X];
    if (vr >= VR_U && vr < VR_U + PLANT_NU) return &m->u[vr - VR_U];
    if (vr >= VR_X0 && vr < VR_X0 + PLANT_NX) return &m->x0[vr - VR_X0];
    if (vr >= VR_P && vr < VR_P + PLANT_NP) return &m->p[vr - VR_P];
    return NULL;
}

static fmi2Status bad(Instance *m, const char *what, fmi2ValueReference vr) {
    if (m->cb.logger != NULL)
        m->cb.logger(m->cb.componentEnvironment, m->name, fmi2Error, "error",
                     "%s: unknown value reference %u", what, (unsigned)vr);
    return fmi2Error;
}

static void defaults(Instance *m) {
    memcpy(m->p, plant_p_default, sizeof(m->p));
    memcpy(m->x0, plant_x0_default, sizeof(m->x0));
    memcpy(m->x, m->x0, sizeof(m->x));
    memset(m->u, 0, sizeof(m->u));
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
    if (guid == NULL || strcmp(guid, FMU_GUID) != 0) return NULL;
    m = (Instance *)cb->allocateMemory(1, sizeof(Instance));
    if (m == NULL) return NULL;
    m->cb = *cb;
    m->name = name;
    defaults(m);
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (m != NULL) m->cb.freeMemory(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real t0,
                               fmi2Boolean d, fmi2Real e) {
    (void)c; (void)a; (void)b; (void)t0; (void)d; (void)e;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *m = (Instance *)c;
    memcpy(m->x, m->x0, sizeof(m->x));
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { defaults((Instance *)c); return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Instance *m = (Instance *)c;
    size_t i;
    for (i = 0; i < n; ++i) {
        double *s = slot(m, vr[i]);
        if (s == NULL) return bad(m, "fmi2GetReal", vr[i]);
        v[i] = *s;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Instance *m = (Instance *)c;
    size_t i;
    for (i = 0; i < n; ++i) {
        double *s = slot(m, vr[i]);
        if (s == NULL || (vr[i] >= VR_X && vr[i] < VR_X + PLANT_NX))
            return bad(m, "fmi2SetReal", vr[i]);
        *s = v[i];
    }
    return fmi2OK;
}

#define NO_VARIABLES(fn, T) \
    fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t n, T v[]) { \
        (void)v; \
        return n ? bad((Instance *)c, #fn, vr[0]) : fmi2OK; \
    }
NO_VARIABLES(fmi2GetInteger, fmi2Integer)
NO_VARIABLES(fmi2GetBoolean, fmi2Boolean)
NO_VARIABLES(fmi2GetString, fmi2String)
NO_VARIABLES(fmi2SetInteger, const fmi2Integer)
NO_VARIABLES(fmi2SetBoolean, const fmi2Boolean)
NO_VARIABLES(fmi2SetString, const fmi2String)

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
    (void)c; (void)vr; (void)n; (void)order; (void)v;
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Instance *m = (Instance *)c;
    int k, n = (int)ceil(h / PLANT_MAX_SUBSTEP_S - 1e-9);
    double x_next[PLANT_NX];
    (void)t; (void)no_prior;
    if (!(h > 0)) return fmi2Error;
    if (n < 1) n = 1;
    m->dt = h / n;
    for (k = 0; k < n; ++k) {
        m->arg[0] = m->x;
        m->arg[1] = m->u;
        m->arg[2] = m->p;
        m->arg[3] = &m->dt;
        m->res[0] = x_next;
        if (PLANT_STEP(m->arg, m->res, m->iw, m->w, 0)) return fmi2Error;
        memcpy(m->x, x_next, sizeof(x_next));
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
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
