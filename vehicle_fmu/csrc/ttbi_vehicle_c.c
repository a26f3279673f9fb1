/*
 * ttbi sprung-mass vehicle as an FMI 2.0 co-simulation FMU written in C (interface ttbi-1).
 *
 * A port of vehicle_fmu/models.py class SprungMass (not made with pythonfmu): each axle is a
 * sprung mass ms on a spring k and damper c over an unsprung mass mu, rigid (kc = 0) or linear
 * (kc > 0) contact. Kinds, in deviations from static equilibrium, z up, r/rdot the axle rail
 * surface (mean of the axle's two wheels of rail_z + irr_z and rail_vz + irr_vz):
 *   A  mu = 0:          ms zs'' + c (zs' - rdot) + k (zs - r) = 0,
 *                       P = ms g - k (zs - r) - c (zs' - rdot)
 *   B  mu > 0, kc = 0:  zu = r prescribed, same sprung equation,
 *                       P = (ms + mu) g - k (zs - r) - c (zs' - rdot) + mu r''  (r'' by the
 *                       backward difference (rdot1 - rdot0)/h, as in models.py)
 *   C  mu > 0, kc > 0:  2 DOF, P = (ms + mu) g + kc (r - zu)
 *   mu = 0 with kc > 0 is refused (singular mass matrix).
 * Each wheel of an axle takes P/2: Fz = -P/2, Q = P/2, Fy = Yf = 0. Each axle is its own car:
 * car[a].az = sprung acceleration of axle a, car[a].ay = 0.
 * Newmark average acceleration (gamma = 1/2, beta = 1/4). Inputs set before fmi2DoStep(t, h)
 * are the values at t + h; outputs after it are the values at t + h. In initialization mode
 * every output read is the static equilibrium on the current inputs.
 *
 * The floating-point operations are written in the order of models.py so that, compiled
 * with -ffp-contract=off, the results agree with the numpy model to the last bits.
 *
 * Parameters: the ttbi-1 set (interface_version, vehicle_type = "sprung_mass", n_cars, speed,
 * x_front, config) plus n_axles (Integer) and per axle j = 1..n_axles the Reals
 * axle[j].offset (m behind the front axle), axle[j].sprung_mass (kg), axle[j].stiffness
 * (N/m), axle[j].damping (N s/m), axle[j].unsprung_mass (kg), axle[j].contact_stiffness (N/m).
 * `config` (a TOML path for the pythonfmu FMU) is NOT read here: a non-empty value is logged
 * as a warning and ignored. `train` and `n_cars` are accepted and ignored (explicit axles).
 *
 * Build configuration: the header ttbi_vehicle_c_config.h, written by master/fmi/cbuild.py
 * and shipped beside this file in the FMU's sources/ (so an importer rebuilds the FMU from
 * sources/ alone, e.g. fmpy compile, without any -D option): TTBI_WHEEL_SLOTS (N, even),
 * TTBI_GUID (the modelDescription's guid), TTBI_DEFAULT_N_AXLES and TTBI_DEFAULT_AXLES (the
 * start values of n_axles and axle[j].*: one ICE-3 power car, so the FMU simulates with its
 * own defaults). The variable layout (value references) below must match master/cbuild.py,
 * which writes modelDescription.xml.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "ttbi_vehicle_c_config.h"


#define NW TTBI_WHEEL_SLOTS          /* wheel slots */
#define NC (NW / 2)                  /* car slots = axle slots */
#define G_ACC 9.81                   /* m/s^2, as vehicle_fmu/trains.py */
#define STR_MAX 4096

/* --- Real value references (see master/cbuild.py: real_layout) ------------------------- */
#define VR_SPEED 0
#define VR_XFRONT 1
#define VR_IN(row, i) (2 + (row) * NW + (i))              /* row 0..7, i = k - 1 */
#define VR_OUT(row, i) (2 + 8 * NW + (row) * NW + (i))    /* x, Fy, Fz, Q, Yf */
#define VR_CAR(row, i) (2 + 13 * NW + (row) * NC + (i))   /* ay, az */
#define VR_WMON(row, i) (2 + 13 * NW + 2 * NC + (row) * NW + (i))  /* QP, dPP */
#define VR_AXLE_H(i) (2 + 15 * NW + 2 * NC + (i))
#define VR_CMON(row, i) (2 + 15 * NW + 3 * NC + (row) * NC + (i))  /* az_front, az_rear, ay_front, ay_rear */
#define VR_APAR(row, i) (2 + 15 * NW + 7 * NC + (row) * NC + (i))  /* offset, ms, k, c, mu, kc */
#define N_REAL (2 + 15 * NW + 13 * NC)

/* Integer value references */
#define VI_N_CARS 0
#define VI_N_WHEELS 1
#define VI_N_CAR_OUTPUTS 2
#define VI_N_AXLES 3
#define N_INT 4

/* String value references */
#define VS_INTERFACE 0
#define VS_TYPE 1
#define VS_CONFIG 2
#define VS_TRAIN 3
#define N_STR 4

enum { MODE_INSTANTIATED, MODE_INIT, MODE_STEP, MODE_TERMINATED, MODE_ERROR };

/* Everything that makes up the FMU state: plain data, copied whole by fmi2GetFMUstate. */
typedef struct {
    double r[N_REAL];
    int ints[N_INT];
    char str[N_STR][STR_MAX];
    int mode;
    int built;           /* model arrays valid for the current parameters */
    int params_dirty;
    double t0, t, h;     /* start time, time of the state, cached step (0 = none) */
    int n_axles;
    int kind[NC];        /* 0 = A, 1 = B, 2 = C */
    double ms[NC], k[NC], c[NC], mu[NC], kc[NC], off[NC];
    double inv_s[NC], i11[NC], i12[NC], i22[NC];
    double zs[NC], vs[NC], as_[NC], zu[NC], vu[NC], au[NC], saz[NC];
} State;

typedef struct {
    State s;
    fmi2CallbackFunctions cb;
    char name[256];
    int logging;
} Comp;

static const char *START_STR[N_STR] = {"ttbi-1", "sprung_mass", "", "ice3"};

static void logmsg(Comp *m, fmi2Status st, const char *fmt, ...) {
    char buf[2048];
    va_list ap;
    if (!m->cb.logger) return;
    if (st == fmi2OK && !m->logging) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    /* '%' in the message would be read as a format by the logger: pass it as an argument */
    m->cb.logger(m->cb.componentEnvironment, m->name, st,
                 st == fmi2Error ? "logStatusError" : st == fmi2Warning ? "logStatusWarning" : "logAll",
                 "%s", buf);
}

static void set_start_values(State *s) {
    int i;
    memset(s, 0, sizeof *s);
    s->r[VR_SPEED] = 200.0 / 3.6;
    s->ints[VI_N_CARS] = 8;
    s->ints[VI_N_AXLES] = TTBI_DEFAULT_N_AXLES;
    for (i = 0; i < 6 * TTBI_DEFAULT_N_AXLES; i++)
        s->r[VR_APAR(i % 6, i / 6)] = TTBI_DEFAULT_AXLES[i / 6][i % 6];
    for (i = 0; i < N_STR; i++) strncpy(s->str[i], START_STR[i], STR_MAX - 1);
    s->mode = MODE_INSTANTIATED;
    s->params_dirty = 1;
}

/* --- the model ------------------------------------------------------------------------- */

static int is_param_vr(fmi2ValueReference vr) {
    return vr == VR_SPEED || vr == VR_XFRONT || vr >= (fmi2ValueReference)VR_APAR(0, 0);
}

/* Check the parameters and copy the axle data; logs every problem, returns 0 on failure. */
static int build(Comp *m) {
    State *s = &m->s;
    int n = s->ints[VI_N_AXLES], j, bad = 0;
    double speed = s->r[VR_SPEED], x0 = s->r[VR_XFRONT];
    static const char *keys[6] = {"offset", "sprung_mass", "stiffness", "damping", "unsprung_mass",
                                  "contact_stiffness"};
    if (strcmp(s->str[VS_INTERFACE], "ttbi-1") != 0) {
        logmsg(m, fmi2Error, "interface_version must be 'ttbi-1', got '%s'", s->str[VS_INTERFACE]);
        bad = 1;
    }
    if (strcmp(s->str[VS_TYPE], "sprung_mass") != 0) {
        logmsg(m, fmi2Error, "vehicle_type: this C FMU implements only 'sprung_mass', got '%s'",
               s->str[VS_TYPE]);
        bad = 1;
    }
    if (!(isfinite(speed) && speed > 0)) {
        logmsg(m, fmi2Error, "speed: must be a finite number > 0 (m/s), got %g", speed);
        bad = 1;
    }
    if (!isfinite(x0)) {
        logmsg(m, fmi2Error, "x_front: must be a finite number (m), got %g", x0);
        bad = 1;
    }
    if (n < 1 || n > NC) {
        logmsg(m, fmi2Error, "n_axles: must be 1..%d (this FMU has %d wheel slots; set n_axles and "
               "axle[j].offset, axle[j].sprung_mass, axle[j].stiffness, ...), got %d", NC, NW, n);
        return 0;
    }
    for (j = 0; j < n; j++) {
        int p;
        for (p = 0; p < 6; p++) {
            double v = s->r[VR_APAR(p, j)];
            if (!isfinite(v) || v < 0) {
                logmsg(m, fmi2Error, "axle[%d].%s: must be finite and >= 0, got %g", j + 1, keys[p], v);
                bad = 1;
            }
        }
        if (!(s->r[VR_APAR(1, j)] > 0)) {
            logmsg(m, fmi2Error, "axle[%d].sprung_mass: must be > 0", j + 1);
            bad = 1;
        }
        if (s->r[VR_APAR(4, j)] == 0 && s->r[VR_APAR(5, j)] > 0) {
            logmsg(m, fmi2Error, "axle[%d]: contact_stiffness > 0 with unsprung_mass = 0: a massless "
                   "wheel on a contact spring has a singular mass matrix; give the wheel a mass or fold "
                   "the contact compliance into stiffness (series) with contact_stiffness = 0", j + 1);
            bad = 1;
        }
        if (j == 0 && s->r[VR_APAR(0, 0)] != 0) {
            logmsg(m, fmi2Error, "axle[1].offset: must be 0 (offsets are behind the front axle)");
            bad = 1;
        }
        if (j > 0 && !(s->r[VR_APAR(0, j)] > s->r[VR_APAR(0, j - 1)])) {
            logmsg(m, fmi2Error, "axle[%d].offset: offsets must be strictly increasing", j + 1);
            bad = 1;
        }
    }
    if (bad) return 0;
    if (s->str[VS_CONFIG][0])
        logmsg(m, fmi2Warning, "config = '%s' is ignored by this C FMU: the axle data come from "
               "n_axles and axle[j].* parameters", s->str[VS_CONFIG]);
    s->n_axles = n;
    for (j = 0; j < n; j++) {
        s->off[j] = s->r[VR_APAR(0, j)];
        s->ms[j] = s->r[VR_APAR(1, j)];
        s->k[j] = s->r[VR_APAR(2, j)];
        s->c[j] = s->r[VR_APAR(3, j)];
        s->mu[j] = s->r[VR_APAR(4, j)];
        s->kc[j] = s->r[VR_APAR(5, j)];
        s->kind[j] = s->kc[j] > 0 ? 2 : (s->mu[j] > 0 ? 1 : 0);
    }
    s->ints[VI_N_WHEELS] = 2 * n;
    s->ints[VI_N_CAR_OUTPUTS] = n;
    s->h = 0.0;
    s->built = 1;
    s->params_dirty = 0;
    return 1;
}

static void axle_rail(const State *s, int a, double *r, double *rd) {
    /* rz = rail_z + irr_z per wheel, then the axle mean (models.py _axle_rail) */
    double rzl = s->r[VR_IN(1, 2 * a)] + s->r[VR_IN(5, 2 * a)];
    double rzr = s->r[VR_IN(1, 2 * a + 1)] + s->r[VR_IN(5, 2 * a + 1)];
    double rvl = s->r[VR_IN(3, 2 * a)] + s->r[VR_IN(7, 2 * a)];
    double rvr = s->r[VR_IN(3, 2 * a + 1)] + s->r[VR_IN(7, 2 * a + 1)];
    *r = 0.5 * (rzl + rzr);
    *rd = 0.5 * (rvl + rvr);
}

static void write_outputs(State *s, double t, const double *r) {
    int a, w;
    double xf = s->r[VR_XFRONT] + s->r[VR_SPEED] * t;
    for (a = 0; a < s->n_axles; a++) {
        double stat = (s->ms[a] + s->mu[a]) * G_ACC, P;
        if (s->kind[a] == 2)
            P = stat + s->kc[a] * (r[a] - s->zu[a]);
        else
            P = stat - s->k[a] * (s->zs[a] - s->zu[a]) - s->c[a] * (s->vs[a] - s->vu[a]) + s->mu[a] * s->au[a];
        for (w = 2 * a; w <= 2 * a + 1; w++) {
            double fz = -0.5 * P, pbar = 0.5 * stat;
            s->r[VR_OUT(0, w)] = xf - s->off[a];
            s->r[VR_OUT(1, w)] = 0.0;
            s->r[VR_OUT(2, w)] = fz;
            s->r[VR_OUT(3, w)] = -fz;
            s->r[VR_OUT(4, w)] = 0.0;
            /* monitors: Q/P (lateral / vertical, 0 without contact) and unloading (Pbar - Q)/Pbar */
            s->r[VR_WMON(0, w)] = 0.0;
            s->r[VR_WMON(1, w)] = (pbar - (-fz)) / pbar;
        }
        s->r[VR_CAR(0, a)] = 0.0;
        s->r[VR_CAR(1, a)] = s->saz[a] / 1.0;  /* one axle per car */
    }
}

/* Static equilibrium on the current inputs: zs = zu = r, velocities = rdot, accelerations 0. */
static void initialize(State *s) {
    double r[NC];
    int a;
    for (a = 0; a < s->n_axles; a++) {
        double rd;
        axle_rail(s, a, &r[a], &rd);
        s->zs[a] = s->zu[a] = r[a];
        s->vs[a] = s->vu[a] = rd;
        s->as_[a] = s->au[a] = s->saz[a] = 0.0;
    }
    s->t = s->t0;
    write_outputs(s, s->t0, r);
}

static void prepare(State *s, double h) {
    int a;
    for (a = 0; a < s->n_axles; a++) {
        double ms = s->ms[a], k = s->k[a], c = s->c[a], mu = s->mu[a], kc = s->kc[a];
        double s11 = ms + 0.5 * h * c + 0.25 * h * h * k;
        double s12 = -(0.5 * h * c + 0.25 * h * h * k);
        double s22 = mu + 0.5 * h * c + 0.25 * h * h * (k + kc);
        double det = s->kind[a] == 2 ? s11 * s22 - s12 * s12 : 1.0;
        s->inv_s[a] = 1.0 / (ms + 0.5 * h * c + 0.25 * h * h * k);
        s->i11[a] = s22 / det;
        s->i12[a] = -s12 / det;
        s->i22[a] = s11 / det;
    }
    s->h = h;
}

static void step(State *s, double t, double h) {
    double r1[NC];
    int a;
    if (h != s->h) prepare(s, h);
    for (a = 0; a < s->n_axles; a++) {
        double rd1, c = s->c[a], k = s->k[a], kc = s->kc[a], as, au;
        double zs_p, vs_p, zu_p, vu_p;
        axle_rail(s, a, &r1[a], &rd1);
        zs_p = s->zs[a] + h * s->vs[a] + 0.25 * h * h * s->as_[a];
        vs_p = s->vs[a] + 0.5 * h * s->as_[a];
        zu_p = s->zu[a] + h * s->vu[a] + 0.25 * h * h * s->au[a];
        vu_p = s->vu[a] + 0.5 * h * s->au[a];
        if (s->kind[a] == 2) {
            double f_s = -c * (vs_p - vu_p) - k * (zs_p - zu_p);
            double f_u = -c * (vu_p - vs_p) - k * (zu_p - zs_p) - kc * (zu_p - r1[a]);
            as = s->i11[a] * f_s + s->i12[a] * f_u;
            au = s->i12[a] * f_s + s->i22[a] * f_u;
            s->zu[a] = zu_p + 0.25 * h * h * au;
            s->vu[a] = vu_p + 0.5 * h * au;
        } else {
            as = (c * (rd1 - vs_p) + k * (r1[a] - zs_p)) * s->inv_s[a];
            au = (rd1 - s->vu[a]) / h;
            s->zu[a] = r1[a];
            s->vu[a] = rd1;
        }
        s->zs[a] = zs_p + 0.25 * h * h * as;
        s->vs[a] = vs_p + 0.5 * h * as;
        s->as_[a] = as;
        s->au[a] = au;
        s->saz[a] = as;
    }
    s->t = t + h;
    write_outputs(s, t + h, r1);
}

/* In initialization mode: (re)build on new parameters, then the static state on the inputs. */
static fmi2Status refresh_init(Comp *m) {
    if (m->s.params_dirty || !m->s.built) {
        if (!build(m)) {
            m->s.mode = MODE_ERROR;
            return fmi2Error;
        }
    }
    initialize(&m->s);
    return fmi2OK;
}

/* --- FMI 2.0 functions ----------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)n; (void)cats;
    ((Comp *)c)->logging = on;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    Comp *m;
    (void)location; (void)visible;
    if (!cb) return NULL;
    m = (Comp *)calloc(1, sizeof(Comp));
    if (!m) return NULL;
    m->cb = *cb;
    strncpy(m->name, name ? name : "vehicle_c", sizeof m->name - 1);
    m->logging = logging;
    if (type != fmi2CoSimulation) {
        logmsg(m, fmi2Error, "only co-simulation is supported");
        free(m);
        return NULL;
    }
    if (!guid || strcmp(guid, TTBI_GUID) != 0) {
        logmsg(m, fmi2Error, "GUID mismatch: expected %s, got %s", TTBI_GUID, guid ? guid : "(null)");
        free(m);
        return NULL;
    }
    set_start_values(&m->s);
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stopDef, fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    ((Comp *)c)->s.t0 = t0;
    ((Comp *)c)->s.t = t0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Comp *m = (Comp *)c;
    if (m->s.mode != MODE_INSTANTIATED) return fmi2Error;
    m->s.mode = MODE_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Comp *m = (Comp *)c;
    fmi2Status st;
    if (m->s.mode != MODE_INIT) return fmi2Error;
    st = refresh_init(m);
    if (st == fmi2OK) m->s.mode = MODE_STEP;
    return st;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ((Comp *)c)->s.mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    set_start_values(&((Comp *)c)->s);
    return fmi2OK;
}

static fmi2Status outputs_ready(Comp *m) {
    if (m->s.mode == MODE_ERROR) return fmi2Error;
    if (m->s.mode == MODE_INIT) return refresh_init(m);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Comp *m = (Comp *)c;
    size_t i;
    fmi2Status st = outputs_ready(m);
    if (st != fmi2OK) return st;
    for (i = 0; i < n; i++) {
        if (vr[i] >= N_REAL) {
            logmsg(m, fmi2Error, "fmi2GetReal: unknown value reference %u", vr[i]);
            return fmi2Error;
        }
        v[i] = m->s.r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Comp *m = (Comp *)c;
    size_t i;
    fmi2Status st = outputs_ready(m);
    if (st != fmi2OK) return st;
    for (i = 0; i < n; i++) {
        if (vr[i] >= N_INT) {
            logmsg(m, fmi2Error, "fmi2GetInteger: unknown value reference %u", vr[i]);
            return fmi2Error;
        }
        v[i] = m->s.ints[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)vr; (void)v;
    if (n) logmsg((Comp *)c, fmi2Error, "fmi2GetBoolean: this FMU has no Boolean variables");
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Comp *m = (Comp *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= N_STR) {
            logmsg(m, fmi2Error, "fmi2GetString: unknown value reference %u", vr[i]);
            return fmi2Error;
        }
        v[i] = m->s.str[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Comp *m = (Comp *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= N_REAL || (vr[i] >= (fmi2ValueReference)VR_IN(0, 0) + 8 * NW && !is_param_vr(vr[i]))) {
            logmsg(m, fmi2Error, "fmi2SetReal: value reference %u is not an input or parameter", vr[i]);
            return fmi2Error;
        }
        if (is_param_vr(vr[i])) {
            if (m->s.mode == MODE_STEP) {
                logmsg(m, fmi2Error, "fmi2SetReal: parameter %u is fixed after initialization", vr[i]);
                return fmi2Error;
            }
            m->s.params_dirty = 1;
        }
        m->s.r[vr[i]] = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    Comp *m = (Comp *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != VI_N_CARS && vr[i] != VI_N_AXLES) {
            logmsg(m, fmi2Error, "fmi2SetInteger: value reference %u is not a parameter", vr[i]);
            return fmi2Error;
        }
        if (m->s.mode == MODE_STEP) return fmi2Error;
        m->s.ints[vr[i]] = v[i];
        m->s.params_dirty = 1;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)vr; (void)v;
    if (n) logmsg((Comp *)c, fmi2Error, "fmi2SetBoolean: this FMU has no Boolean variables");
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    Comp *m = (Comp *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= N_STR) {
            logmsg(m, fmi2Error, "fmi2SetString: unknown value reference %u", vr[i]);
            return fmi2Error;
        }
        if (m->s.mode == MODE_STEP) return fmi2Error;
        if (v[i] && strlen(v[i]) >= STR_MAX) {
            logmsg(m, fmi2Error, "fmi2SetString: value of %u longer than %d characters", vr[i], STR_MAX - 1);
            return fmi2Error;
        }
        strncpy(m->s.str[vr[i]], v[i] ? v[i] : "", STR_MAX - 1);
        m->s.params_dirty = 1;
    }
    return fmi2OK;
}

/* FMU state: the whole State struct (plain data, no pointers). */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *st) {
    State *copy = *st ? (State *)*st : (State *)malloc(sizeof(State));
    if (!copy) return fmi2Error;
    memcpy(copy, &((Comp *)c)->s, sizeof(State));
    *st = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate st) {
    if (!st) return fmi2Error;
    memcpy(&((Comp *)c)->s, st, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *st) {
    (void)c;
    if (st) {
        free(*st);
        *st = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate st, size_t *size) {
    (void)c; (void)st;
    *size = sizeof(State);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate st, fmi2Byte buf[], size_t size) {
    (void)c;
    if (!st || size < sizeof(State)) return fmi2Error;
    memcpy(buf, st, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte buf[], size_t size, fmi2FMUstate *st) {
    (void)c;
    if (size != sizeof(State)) return fmi2Error;
    if (!*st) *st = malloc(sizeof(State));
    if (!*st) return fmi2Error;
    memcpy(*st, buf, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real du[],
                                        fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    logmsg((Comp *)c, fmi2Error, "fmi2GetDirectionalDerivative is not provided");
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
    (void)vr; (void)n; (void)order; (void)v;
    logmsg((Comp *)c, fmi2Error, "fmi2SetRealInputDerivatives: canInterpolateInputs is false");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[]) {
    (void)vr; (void)n; (void)order; (void)v;
    logmsg((Comp *)c, fmi2Error, "fmi2GetRealOutputDerivatives: maxOutputDerivativeOrder is 0");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Comp *m = (Comp *)c;
    (void)noSetPrior;
    if (m->s.mode != MODE_STEP) {
        logmsg(m, fmi2Error, "fmi2DoStep outside step mode");
        return fmi2Error;
    }
    if (!(h > 0 && isfinite(h))) {
        logmsg(m, fmi2Error, "fmi2DoStep: step size must be positive and finite, got %g", h);
        return fmi2Error;
    }
    step(&m->s, t, h);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)c; (void)k; *v = fmi2OK; return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    (void)k;
    if (k == fmi2LastSuccessfulTime) { *v = ((Comp *)c)->s.t; return fmi2OK; }
    return fmi2Discard;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)c; (void)k;
    if (k == fmi2Terminated) { *v = fmi2False; return fmi2OK; }
    return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)c; (void)k; (void)v; return fmi2Discard;
}
