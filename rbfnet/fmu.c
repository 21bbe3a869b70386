/* An rbfnet ROM as an FMI 2.0 co-simulation FMU (see rbfnet/fmu.py, which writes model.h beside
 * this file: the ROM's weights, normalisers, input set and flight condition as constants).
 *
 * The ROM is the closed-loop NARX map of rbfnet (rbfnet/narx.py), one step per ROM time step dt:
 *
 *     y[k] = map(x_k),  x_k = [ y[k-1], ..., y[k-n],  u[k-1+lead], ..., u[k-n] ]   (standardised)
 *
 * (kernel.c, included below, holds the map). With lead = 1 the loads at instant k depend on the
 * motion at instant k (direct feedthrough): the outputs at a communication point are the loads at
 * that instant for the motion inputs set there, computed when they are read; fmi2DoStep commits
 * them to the lag buffers and advances. With lead = 0 they depend on the past only. The first
 * instant is steady flow at the motion there (the map's fixed point, or the trim loads given as
 * parameters), as rbfnet.rom.ROM.predict starts. A fused ROM carries its secondary ROM (the cheap
 * level) as a second map whose loads join the primary's inputs at the same instant.
 *
 * The communication step must be a whole number of ROM steps; inside a longer step the inputs
 * follow their first derivatives where the master set them (fmi2SetRealInputDerivatives), else
 * they are held. Loads that leave the training-derived bound (10 training envelopes) or stop being
 * finite end the run with fmi2Error, as ROM.predict raises PredictionDiverged.
 *
 * Written for FMI 2.0 (the function names, types and semantics of the standard); compiled as a
 * shared library it exports the plain fmi2 names, compiled from source with FMI2_FUNCTION_PREFIX
 * defined they carry that prefix. Three more entry points, outside FMI, run the same step on a
 * caller's buffer (rbfnet_stepper_size, _reset, _step: rbfnet.rom.Stepper through rbfnet/native.py).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define RBFNET_MAP_ONLY
#include "kernel.c"

/* ---- the FMI 2.0 types (the standard's fmi2TypesPlatform.h and fmi2FunctionTypes.h) ---------- */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
#define fmi2True 1
#define fmi2False 0

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

/* exported names: plain in a shared library, prefixed for a source-code FMU linked statically */
#if defined(_WIN32)
#define RBFNET_EXPORT __declspec(dllexport)
#else
#define RBFNET_EXPORT __attribute__((visibility("default")))
#endif
#ifdef FMI2_FUNCTION_PREFIX
#define RBFNET_PASTE2(a, b) a##b
#define RBFNET_PASTE(a, b) RBFNET_PASTE2(a, b)
#define FMI2(name) RBFNET_PASTE(FMI2_FUNCTION_PREFIX, name)
#else
#define FMI2(name) name
#endif

/* ---- one ROM (the primary, or a fused ROM's secondary) -------------------------------------- */
typedef struct {
    long n, p, lead, m, ry, ru, K; /* lags, outputs, input lead, inputs, RBF entries, centres */
    int code;                      /* input set: 0 effective (alpha_e, alpha_e_dot_hat, q_hat), 1 paper */
    long m_set, n_mem;             /* the input set's channels, memory channels (after them) */
    int with_mach;                 /* M is an input (after the memory channels) */
    double V, chord, pivot, mach;  /* flight condition: m/s, m, x/c, - */
    long secondary;                /* index of the secondary ROM in RBFNET_ROMS, or -1 */
    int residual;                  /* the map predicts d = y - y~; the loads are y~ + d */
    double bound;                  /* |y| bound, standardised (ROM.divergence_bound) */
    const double *mem_gain;        /* (n_mem,) e_j = exp(-ds / tau_j) */
    const double *u_mean, *u_std;  /* (m,) */
    const double *y_mean, *y_std;  /* (p,) */
    const double *c, *w;           /* (ry + ru, K) centres, inverse squared widths (kernel.c) */
    const double *W, *L, *bias;    /* (p, K), (p, D), (p,) */
    /* a ROM across Mach numbers (rbfnet.similarity): the Mach number is the parameter `mach` */
    int time_base;                 /* 0 physical, 1 convective, 2 compressible: the ROM step at M */
    int scaling;                   /* load scaling code: the map's loads are f(M) / f(M_ref) x the physical ones */
    long mach_order;               /* channels u_set (M - M_ref)^j, j = 1 .. mach_order, after memory */
    double sound, dt_ref;          /* speed of sound m/s; the ROM step at M_ref, s */
    const double *inv_tau;         /* (n_mem,) 1 / tau_j, semichords^-1 */
    long head_order;               /* q: the head W + sum_j (M - M_ref)^j W_j, j = 1 .. q (rbfnet.narx) */
    const double *W_s, *bias_s;    /* (q, p, K), (q, p) */
    long linear_order;             /* r: the linear term L + sum_j (M - M_ref)^j L_j, j = 1 .. r */
    const double *L_s;             /* (r, p, D) */
    int states;                    /* the B-L model's hidden states that are inputs (model.states): 0, 3 .. BL_OUT */
    const double *bl;              /* (BL_N,) its chain's constants (rbfnet.chain.CONSTANTS) */
} rbfnet_rom;

#include "model.h"
#include "formulas.h" /* generated from rbfnet/inputs.py, rbfnet/similarity.py and rbfnet/aero/model.py */

#include "chain.c"   /* the causal B-L chain of a ROM with model.states (rbfnet.chain) */

/* the ROM's memory between steps, per ROM: lag buffers (standardised, newest first) and the memory
 * channels (physical) of the last instant */
typedef struct {
    double y_hist[RBFNET_MAX_LAGS * RBFNET_MAX_P];                 /* y[k-1], ..., y[k-n] */
    double u_hist[(RBFNET_MAX_LAGS + 1) * RBFNET_MAX_M];           /* u[k-1], ..., u[k-n-lead] */
    double mem[RBFNET_MAX_M];                                      /* a_j[k-1] */
    double bl[BL_STATE];                                           /* the B-L chain at k-1 */
} rom_state;

/* the flight condition a ROM runs at: the reference's, or that of the parameter `mach` */
typedef struct {
    double V, mach, fac;           /* m/s; -; load factor f(M) / f(M_ref) */
    double gain[RBFNET_MAX_M];     /* e_j = exp(-ds(M) / tau_j) */
    double W[RBFNET_MAX_P * RBFNET_MAX_K], bias[RBFNET_MAX_P]; /* the head at M: (p, K), (p,) */
    double L[RBFNET_MAX_P * RBFNET_MAX_D];                     /* the linear term at M: (p, D) */
} rom_cond;

/* what instant k computes before it is committed */
typedef struct {
    double us[RBFNET_MAX_M];  /* u[k] standardised */
    double mem[RBFNET_MAX_M]; /* a_j[k] */
    double bl[BL_STATE];      /* the B-L chain at k */
    double y[RBFNET_MAX_P];   /* y[k] standardised (d[k] of a residual ROM) */
    double loads[RBFNET_MAX_P]; /* the loads at k, physical: y, or y~ + d */
} rom_pending;

#define N_REAL (RBFNET_N_MOTION + RBFNET_P + RBFNET_P + 2 * RBFNET_ACROSS)
#define VR_OUT RBFNET_N_MOTION                  /* loads: VR_OUT ... VR_OUT + p - 1 */
#define VR_TRIM (RBFNET_N_MOTION + RBFNET_P)    /* trim loads (parameters) */
#define VR_MACH (RBFNET_N_MOTION + 2 * RBFNET_P) /* across Mach numbers: the parameter mach, */
#define VR_STEP (VR_MACH + 1)                   /* and the calculated parameter rom_step (s) */
#define VR_OUT_OF_RANGE 0                       /* Boolean value references */
#define VR_USE_TRIM 1

enum { ST_INSTANTIATED, ST_INIT, ST_STEP, ST_TERMINATED, ST_ERROR };

typedef struct {
    char magic[8];
    int mode;
    double t;                       /* current communication point (s) */
    long k;                         /* ROM instants committed (the next to compute is k) */
    double real[N_REAL];            /* motion inputs, output loads, trim parameters[, mach, rom_step] */
    double dt;                      /* the ROM step at the current Mach number (s) */
    rom_cond cond[RBFNET_N_ROM];
    double deriv[RBFNET_N_MOTION];  /* first derivatives of the motion inputs for the next step */
    int use_trim, out_of_range, warned;
    int fresh;                      /* pending matches the inputs */
    rom_state st[RBFNET_N_ROM];
    rom_pending pend[RBFNET_N_ROM];
} rbfnet_data;

typedef struct {
    rbfnet_data d;
    char *name;
    fmi2CallbackFunctions cb;
    int logging;
    /* scratch of one evaluation (a regressor and the map's work arrays, twice for the steady
     * start's probes): on the heap with the instance, not the host thread's stack */
    double work[2 * RBFNET_MAX_D + 2 * RBFNET_MAX_K];
} rbfnet_instance;

static void log_msg(rbfnet_instance *in, fmi2Status status, const char *category, const char *fmt, ...)
{
    char buf[1024];
    va_list ap;
    if (!in || !in->cb.logger) return;
    if (status == fmi2OK && !in->logging) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    in->cb.logger(in->cb.componentEnvironment, in->name, status, category, "%s", buf);
}

/* (m,) physical inputs of ROM r at a motion state mo (RBFNET_N_MOTION: theta rad, theta_dot
 * rad/s, h m, h_dot m/s[, theta_ddot rad/s^2, h_ddot m/s^2]): the input set's formula
 * (formulas.h, generated from rbfnet/inputs.py), its memory channels continued from mem_prev
 * (NULL: steady), M, and the secondary's loads low (physical, p of the secondary) of a fused ROM. */
static void rom_inputs(const rbfnet_rom *R, const rom_cond *C, const double *mo, const double *mem_prev,
                       const double *bl_prev, const double *low, double *u, double *mem, double *bl)
{
    const double th = mo[0], thd = mo[1], h = mo[2], hd = mo[3];
    const double V = C->V, ch = R->chord;
    if (R->code == 0) {
        const double thdd = RBFNET_N_MOTION > 4 ? mo[4] : 0.0, hdd = RBFNET_N_MOTION > 5 ? mo[5] : 0.0;
        rbfnet_effective(th, thd, thdd, hd, hdd, atan(hd / V), V, ch, R->pivot, u);
    } else {
        rbfnet_paper(th, thd, h, hd, V, ch, u);
    }
    long j = R->m_set; /* after the set's channels */
    for (long i = 0; i < R->n_mem; i++) {
        /* a_j[k] = e_j a_j[k-1] + (1 - e_j) angle[k] */
        mem[i] = mem_prev ? rbfnet_memory_step(mem_prev[i], u[0], C->gain[i]) : u[0];
        u[j++] = mem[i];
    }
    /* the physics model's states after the memory (bl_prev NULL: steady start) */
    if (R->states) {
        const double thdd = RBFNET_N_MOTION > 4 ? mo[4] : 0.0, hdd = RBFNET_N_MOTION > 5 ? mo[5] : 0.0;
        double o[BL_OUT]; /* the chain's channels; the ROM reads the first R->states of them */
        bl_step(R->bl, bl_prev, th, thd, atan(hd / V), hd, thdd, hdd, o, bl);
        for (int i = 0; i < R->states; i++) u[j++] = o[i];
    }
    /* the set's channels x (M - M_ref)^j (rbfnet.inputs.scheduled) */
    for (long q = 1; q <= R->mach_order; q++)
        for (long i = 0; i < R->m_set; i++) u[j++] = rbfnet_schedule_term(u[i], C->mach - R->mach, (double)q);
    if (R->with_mach) u[j++] = C->mach;
    if (R->secondary >= 0) {
        const long ps = RBFNET_ROMS[R->secondary].p;
        for (long q = 0; q < ps; q++) u[j++] = low[q];
    }
}

/* y = map(x) for ROM R at its condition C (kernel.c); work holds ry + ru + K doubles */
static void map_call(const rbfnet_rom *R, const rom_cond *C, const double *x, double *y, double *work)
{
    const long D = R->n * R->p + (R->n + R->lead) * R->m;
    rbfnet_map(R->p, R->n * R->p, R->ry, R->ru, R->K, D, x, R->c, R->w, C->W, C->L, C->bias, INFINITY, work,
               work + R->ry + R->ru, y);
}

/* The steady outputs at inputs us (standardised): kernel.c's solve, the loaded ROM's */
static void steady(const rbfnet_rom *R, const rom_cond *C, const double *us, double *y, double *work)
{
    double t[RBFNET_MAX_P * (RBFNET_MAX_P + 6)];
    rbfnet_steady_one(R->p, R->n, R->lead, R->m, R->ry, R->ru, R->K, us, R->c, R->w, C->W, C->L, C->bias, 50,
                      1e-12, work, work + RBFNET_MAX_D, work + RBFNET_MAX_D + R->ry + R->ru, t, y);
}

/* The head and the linear term at the condition's Mach number: W + sum_j dM^j W_j,
 * b + sum_j dM^j b_j, L + sum_j dM^j L_j (NARX.specialise) */
static void set_head(const rbfnet_rom *R, rom_cond *C)
{
    const long pk = R->p * R->K;
    const long pd = R->p * (R->n * R->p + (R->n + R->lead) * R->m);
    const double dm = C->mach - R->mach;
    memcpy(C->W, R->W, sizeof(double) * (size_t)pk);
    memcpy(C->bias, R->bias, sizeof(double) * (size_t)R->p);
    memcpy(C->L, R->L, sizeof(double) * (size_t)pd);
    double f = 1.0;
    for (long q = 0; q < R->head_order; q++) {
        f *= dm; /* dM^(q + 1) */
        for (long i = 0; i < pk; i++) C->W[i] += f * R->W_s[q * pk + i];
        for (long i = 0; i < R->p; i++) C->bias[i] += f * R->bias_s[q * R->p + i];
    }
    f = 1.0;
    for (long q = 0; q < R->linear_order; q++) {
        f *= dm;
        for (long i = 0; i < pd; i++) C->L[i] += f * R->L_s[q * pd + i];
    }
}

/* Instant k of ROM r (and, first, of its secondary) into pend[r] from the committed state: the
 * steady start when k == 0. Returns 0, or the index + 1 of the ROM whose loads left its bound. */
static int rom_eval(rbfnet_data *D, long r, const double *mo, double *work)
{
    const rbfnet_rom *R = &RBFNET_ROMS[r];
    rom_state *S = &D->st[r];
    rom_pending *P = &D->pend[r];
    double low[RBFNET_MAX_P] = {0}, u[RBFNET_MAX_M];
    const long n = R->n, p = R->p, m = R->m;
    if (R->secondary >= 0) {
        const rbfnet_rom *Q = &RBFNET_ROMS[R->secondary];
        int bad = rom_eval(D, R->secondary, mo, work);
        if (bad) return bad;
        for (long q = 0; q < Q->p; q++) low[q] = D->pend[R->secondary].loads[q];
    }
    const rom_cond *C = &D->cond[r];
    rom_inputs(R, C, mo, D->k == 0 ? NULL : S->mem, D->k == 0 ? NULL : S->bl, low, u, P->mem, P->bl);
    for (long j = 0; j < m; j++) P->us[j] = (u[j] - R->u_mean[j]) / R->u_std[j];
    if (D->k == 0) {
        if (r == 0 && D->use_trim)
            for (long q = 0; q < p; q++)
                P->y[q] = ((D->real[VR_TRIM + q] - (R->residual ? low[q] : 0.0)) * C->fac - R->y_mean[q]) / R->y_std[q];
        else
            steady(R, C, P->us, P->y, work);
    } else {
        /* x_k = [y[k-1..k-n], u[k..k-n] (lead 1) or u[k-1..k-n] (lead 0)] */
        double *x = work, *w2 = work + RBFNET_MAX_D;
        memcpy(x, S->y_hist, sizeof(double) * (size_t)(n * p));
        if (R->lead) {
            memcpy(x + n * p, P->us, sizeof(double) * (size_t)m);
            memcpy(x + n * p + m, S->u_hist, sizeof(double) * (size_t)(n * m));
        } else {
            memcpy(x + n * p, S->u_hist, sizeof(double) * (size_t)(n * m));
        }
        map_call(R, C, x, P->y, w2);
    }
    for (long q = 0; q < p; q++) {
        /* the steady start is held to being finite only, as ROM.predict and the NumPy stepper hold it */
        if (!isfinite(P->y[q]) || (D->k > 0 && fabs(P->y[q]) > R->bound)) return (int)r + 1;
        P->loads[q] = (P->y[q] * R->y_std[q] + R->y_mean[q]) / C->fac + (R->residual ? low[q] : 0.0);
    }
    return 0;
}

/* pend -> state for every ROM: the lag buffers shift in instant k (k == 0 fills them: steady past) */
static void commit(rbfnet_data *D)
{
    for (long r = 0; r < RBFNET_N_ROM; r++) {
        const rbfnet_rom *R = &RBFNET_ROMS[r];
        rom_state *S = &D->st[r];
        const rom_pending *P = &D->pend[r];
        const long n = R->n, p = R->p, m = R->m, nu = n + R->lead;
        if (D->k == 0) {
            for (long j = 0; j < n; j++) memcpy(S->y_hist + j * p, P->y, sizeof(double) * (size_t)p);
            for (long j = 0; j < nu; j++) memcpy(S->u_hist + j * m, P->us, sizeof(double) * (size_t)m);
        } else {
            memmove(S->y_hist + p, S->y_hist, sizeof(double) * (size_t)((n - 1) * p));
            memcpy(S->y_hist, P->y, sizeof(double) * (size_t)p);
            memmove(S->u_hist + m, S->u_hist, sizeof(double) * (size_t)((nu - 1) * m));
            memcpy(S->u_hist, P->us, sizeof(double) * (size_t)m);
        }
        memcpy(S->mem, P->mem, sizeof(double) * (size_t)R->n_mem);
        memcpy(S->bl, P->bl, sizeof S->bl);
    }
    D->k += 1;
}

/* whether the primary's base inputs (input set, memory) leave the training range by more than 5 %
 * of the channel's span, as ROM.range_report judges a motion */
static int outside(const rbfnet_data *D)
{
    const rbfnet_rom *R = &RBFNET_ROMS[0];
    for (long j = 0; j < RBFNET_N_BASE; j++) {
        if (!RBFNET_RANGE_ON[j]) continue;
        const double u = D->pend[0].us[j] * R->u_std[j] + R->u_mean[j];
        const double lo = RBFNET_RANGE_LO[j], hi = RBFNET_RANGE_HI[j];
        const double span = hi - lo > 1e-12 ? hi - lo : 1e-12;
        /* M, the last base channel of a ROM across Mach numbers: ROM.range_report's own margin */
        const double tol = RBFNET_ACROSS && j == RBFNET_N_BASE - 1 ? RBFNET_MACH_TOL : 0.05 * span;
        if (lo - u > tol || u - hi > tol) return 1;
    }
    return 0;
}

/* the loads at the current instant for motion mo: evaluate, publish the outputs */
static fmi2Status evaluate(rbfnet_instance *in, const double *mo)
{
    rbfnet_data *D = &in->d;
    int bad = rom_eval(D, 0, mo, in->work);
    if (bad) {
        log_msg(in, fmi2Error, "logStatusError",
                "prediction diverged at step %ld (t = %.6g s): the %s ROM's loads left %g standard deviations of its "
                "training loads; the motion is probably outside the training range",
                D->k, D->t, bad == 1 ? "primary" : "secondary", RBFNET_ROMS[bad - 1].bound);
        D->mode = ST_ERROR;
        return fmi2Error;
    }
    for (long q = 0; q < RBFNET_P; q++) D->real[VR_OUT + q] = D->pend[0].loads[q];
    D->out_of_range = outside(D);
    if (D->out_of_range && !D->warned) {
        D->warned = 1;
        log_msg(in, fmi2Warning, "logStatusWarning",
                "t = %.6g s: the motion left the training range (out_of_range = true); the loads are extrapolated",
                D->t);
    }
    D->fresh = 1;
    return fmi2OK;
}

static fmi2Status ensure(rbfnet_instance *in)
{
    if (in->d.mode == ST_ERROR) return fmi2Error;
    if (in->d.mode == ST_INSTANTIATED || in->d.fresh) return fmi2OK;
    return evaluate(in, in->d.real);
}

/* ---- the FMI 2.0 functions ------------------------------------------------------------------ */
RBFNET_EXPORT const char *FMI2(fmi2GetTypesPlatform)(void) { return "default"; }
RBFNET_EXPORT const char *FMI2(fmi2GetVersion)(void) { return "2.0"; }

RBFNET_EXPORT fmi2Status FMI2(fmi2SetDebugLogging)(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[])
{
    (void)n;
    (void)cats;
    ((rbfnet_instance *)c)->logging = on;
    return fmi2OK;
}

/* every ROM's condition at Mach number mach (the reference's for a ROM of one condition), as
 * rbfnet.similarity defines it: the ROM step dt(M) = dt_ref rate(ref) / rate(M), the memory gains
 * at the semichords of that step, the load factor */
static void set_condition(rbfnet_data *D, double mach)
{
    for (long r = 0; r < RBFNET_N_ROM; r++) {
        const rbfnet_rom *R = &RBFNET_ROMS[r];
        rom_cond *C = &D->cond[r];
        if (!RBFNET_ACROSS) {
            C->V = R->V;
            C->mach = R->mach;
            C->fac = 1.0;
            for (long i = 0; i < R->n_mem; i++) C->gain[i] = R->mem_gain[i];
            set_head(R, C);
            if (r == 0) D->dt = RBFNET_DT;
            continue;
        }
        const double b2 = 1.0 - mach * mach, b2ref = 1.0 - R->mach * R->mach;
        const double V = mach * R->sound;
        /* dt(M) = dt_s rate(ref) / rate(M) (rbfnet.similarity.step) */
        const double dt = R->dt_ref * rbfnet_rate(R->time_base, R->V, R->chord, b2ref) /
                          rbfnet_rate(R->time_base, V, R->chord, b2);
        const double ds = rbfnet_semichords(V, dt, R->chord); /* semichords per ROM step */
        C->V = V;
        C->mach = mach;
        C->fac = rbfnet_scale(R->scaling, b2) / rbfnet_scale(R->scaling, b2ref);
        for (long i = 0; i < R->n_mem; i++) C->gain[i] = exp(-ds * R->inv_tau[i]);
        set_head(R, C);
        if (r == 0) {
            D->dt = dt;
            D->real[VR_STEP] = dt;
        }
    }
}

static void reset_data(rbfnet_data *D)
{
    memset(D, 0, sizeof *D);
    memcpy(D->magic, "rbfnet1", 8);
    D->mode = ST_INSTANTIATED;
    if (RBFNET_ACROSS) D->real[VR_MACH] = RBFNET_ROMS[0].mach;
    set_condition(D, RBFNET_ROMS[0].mach);
}

RBFNET_EXPORT fmi2Component FMI2(fmi2Instantiate)(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                                                  const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                                  fmi2Boolean loggingOn)
{
    (void)location;
    (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    rbfnet_instance *in = functions->allocateMemory(1, sizeof(rbfnet_instance));
    if (!in) return NULL;
    memcpy((void *)&in->cb, functions, sizeof *functions);
    in->logging = loggingOn;
    const char *nm = name ? name : "rbfnet";
    in->name = functions->allocateMemory(strlen(nm) + 1, 1);
    if (!in->name) {
        functions->freeMemory(in);
        return NULL;
    }
    strcpy(in->name, nm);
    if (type != fmi2CoSimulation) {
        log_msg(in, fmi2Error, "logStatusError", "this FMU is for co-simulation only (fmi2CoSimulation)");
        functions->freeMemory(in->name);
        functions->freeMemory(in);
        return NULL;
    }
    if (guid && strcmp(guid, RBFNET_GUID) != 0) {
        log_msg(in, fmi2Error, "logStatusError", "GUID %s does not match this FMU's %s", guid, RBFNET_GUID);
        functions->freeMemory(in->name);
        functions->freeMemory(in);
        return NULL;
    }
    reset_data(&in->d);
    return in;
}

RBFNET_EXPORT void FMI2(fmi2FreeInstance)(fmi2Component c)
{
    rbfnet_instance *in = c;
    if (!in) return;
    fmi2CallbackFreeMemory f = in->cb.freeMemory;
    f(in->name);
    f(in);
}

RBFNET_EXPORT fmi2Status FMI2(fmi2SetupExperiment)(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real t0,
                                                   fmi2Boolean stopDef, fmi2Real t1)
{
    (void)tolDef;
    (void)tol;
    (void)stopDef;
    (void)t1;
    ((rbfnet_instance *)c)->d.t = t0;
    return fmi2OK;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2EnterInitializationMode)(fmi2Component c)
{
    ((rbfnet_instance *)c)->d.mode = ST_INIT;
    ((rbfnet_instance *)c)->d.fresh = 0;
    return fmi2OK;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2ExitInitializationMode)(fmi2Component c)
{
    rbfnet_instance *in = c;
    in->d.mode = ST_STEP;
    return ensure(in);
}

RBFNET_EXPORT fmi2Status FMI2(fmi2Terminate)(fmi2Component c)
{
    ((rbfnet_instance *)c)->d.mode = ST_TERMINATED;
    return fmi2OK;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2Reset)(fmi2Component c)
{
    reset_data(&((rbfnet_instance *)c)->d);
    return fmi2OK;
}

static int is_output(fmi2ValueReference v) { return v >= VR_OUT && v < VR_OUT + RBFNET_P; }

RBFNET_EXPORT fmi2Status FMI2(fmi2GetReal)(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                           fmi2Real value[])
{
    rbfnet_instance *in = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_REAL) {
            log_msg(in, fmi2Error, "logStatusError", "fmi2GetReal: no Real variable with value reference %u", vr[i]);
            return fmi2Error;
        }
        if (is_output(vr[i]) && in->d.mode != ST_INSTANTIATED) {
            fmi2Status s = ensure(in);
            if (s != fmi2OK) return s;
        }
        value[i] = in->d.real[vr[i]];
    }
    return fmi2OK;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2SetReal)(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                           const fmi2Real value[])
{
    rbfnet_instance *in = c;
    for (size_t i = 0; i < nvr; i++) {
        const fmi2ValueReference v = vr[i];
        if (RBFNET_ACROSS && v == VR_MACH && in->d.mode <= ST_INIT) {
            if (!(value[i] > 0.0 && value[i] < 1.0)) {
                log_msg(in, fmi2Error, "logStatusError", "fmi2SetReal: mach = %g, not a subsonic Mach number", value[i]);
                return fmi2Error;
            }
            if (value[i] < RBFNET_MACH_LO - RBFNET_MACH_TOL || value[i] > RBFNET_MACH_HI + RBFNET_MACH_TOL)
                log_msg(in, fmi2Warning, "logStatusWarning",
                        "mach = %g is outside the trained Mach range [%g, %g]; the loads are extrapolated", value[i],
                        RBFNET_MACH_LO, RBFNET_MACH_HI);
            in->d.real[v] = value[i];
            set_condition(&in->d, value[i]);
            in->d.fresh = 0;
        } else if (v < RBFNET_N_MOTION || (v >= VR_TRIM && v < VR_TRIM + RBFNET_P && in->d.mode <= ST_INIT)) {
            if (!isfinite(value[i])) {
                log_msg(in, fmi2Error, "logStatusError", "fmi2SetReal: value reference %u set to a non-finite value", v);
                return fmi2Error;
            }
            in->d.real[v] = value[i];
            in->d.fresh = 0;
        } else {
            log_msg(in, fmi2Error, "logStatusError",
                    "fmi2SetReal: value reference %u is not a motion input%s", v,
                    v >= VR_TRIM && v < VR_TRIM + RBFNET_P ? " (a trim load is fixed after initialization)"
                    : RBFNET_ACROSS && v == VR_MACH     ? " (mach is fixed after initialization)"
                                                         : "");
            return fmi2Error;
        }
    }
    return fmi2OK;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2GetBoolean)(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                              fmi2Boolean value[])
{
    rbfnet_instance *in = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == VR_OUT_OF_RANGE) {
            if (in->d.mode != ST_INSTANTIATED) {
                fmi2Status s = ensure(in);
                if (s != fmi2OK) return s;
            }
            value[i] = in->d.out_of_range;
        } else if (vr[i] == VR_USE_TRIM) {
            value[i] = in->d.use_trim;
        } else {
            log_msg(in, fmi2Error, "logStatusError", "fmi2GetBoolean: no Boolean variable with value reference %u", vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2SetBoolean)(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                              const fmi2Boolean value[])
{
    rbfnet_instance *in = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_USE_TRIM || in->d.mode > ST_INIT) {
            log_msg(in, fmi2Error, "logStatusError", "fmi2SetBoolean: value reference %u cannot be set now", vr[i]);
            return fmi2Error;
        }
        in->d.use_trim = value[i] != fmi2False;
        in->d.fresh = 0;
    }
    return fmi2OK;
}

/* this FMU has Real and Boolean variables only: an empty call succeeds, any other is refused */
static fmi2Status none_of(fmi2Component c, size_t nvr, const char *type)
{
    if (nvr == 0) return fmi2OK;
    log_msg(c, fmi2Error, "logStatusError", "this FMU has no %s variables", type);
    return fmi2Error;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2GetInteger)(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                              fmi2Integer value[])
{
    (void)vr;
    (void)value;
    return none_of(c, nvr, "Integer");
}

RBFNET_EXPORT fmi2Status FMI2(fmi2SetInteger)(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                              const fmi2Integer value[])
{
    (void)vr;
    (void)value;
    return none_of(c, nvr, "Integer");
}

RBFNET_EXPORT fmi2Status FMI2(fmi2GetString)(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                             fmi2String value[])
{
    (void)vr;
    (void)value;
    return none_of(c, nvr, "String");
}

RBFNET_EXPORT fmi2Status FMI2(fmi2SetString)(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                             const fmi2String value[])
{
    (void)vr;
    (void)value;
    return none_of(c, nvr, "String");
}

/* the FMU state is the instance's data: copied, restored and serialised whole */
RBFNET_EXPORT fmi2Status FMI2(fmi2GetFMUstate)(fmi2Component c, fmi2FMUstate *state)
{
    rbfnet_instance *in = c;
    if (!*state) *state = in->cb.allocateMemory(1, sizeof(rbfnet_data));
    if (!*state) return fmi2Error;
    memcpy(*state, &in->d, sizeof(rbfnet_data));
    return fmi2OK;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2SetFMUstate)(fmi2Component c, fmi2FMUstate state)
{
    if (!state || memcmp(((rbfnet_data *)state)->magic, "rbfnet1", 8) != 0) return fmi2Error;
    memcpy(&((rbfnet_instance *)c)->d, state, sizeof(rbfnet_data));
    return fmi2OK;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2FreeFMUstate)(fmi2Component c, fmi2FMUstate *state)
{
    if (state && *state) {
        ((rbfnet_instance *)c)->cb.freeMemory(*state);
        *state = NULL;
    }
    return fmi2OK;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2SerializedFMUstateSize)(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    (void)c;
    (void)state;
    *size = sizeof(rbfnet_data) + sizeof(RBFNET_GUID);
    return fmi2OK;
}

/* bytes: this FMU's GUID (a state of another ROM is refused), then the data */
RBFNET_EXPORT fmi2Status FMI2(fmi2SerializeFMUstate)(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[],
                                                     size_t size)
{
    (void)c;
    if (size < sizeof(rbfnet_data) + sizeof(RBFNET_GUID)) return fmi2Error;
    memcpy(bytes, RBFNET_GUID, sizeof(RBFNET_GUID));
    memcpy(bytes + sizeof(RBFNET_GUID), state, sizeof(rbfnet_data));
    return fmi2OK;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2DeSerializeFMUstate)(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                                       fmi2FMUstate *state)
{
    rbfnet_instance *in = c;
    if (size != sizeof(rbfnet_data) + sizeof(RBFNET_GUID) || memcmp(bytes, RBFNET_GUID, sizeof(RBFNET_GUID)) != 0) {
        log_msg(in, fmi2Error, "logStatusError", "the serialized state is not one of this FMU");
        return fmi2Error;
    }
    if (!*state) *state = in->cb.allocateMemory(1, sizeof(rbfnet_data));
    if (!*state) return fmi2Error;
    memcpy(*state, bytes + sizeof(RBFNET_GUID), sizeof(rbfnet_data));
    return fmi2OK;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2GetDirectionalDerivative)(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                                            const fmi2ValueReference z[], size_t nz,
                                                            const fmi2Real dv[], fmi2Real dz[])
{
    (void)u;
    (void)nu;
    (void)z;
    (void)nz;
    (void)dv;
    (void)dz;
    log_msg(c, fmi2Error, "logStatusError", "directional derivatives are not provided");
    return fmi2Error;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2SetRealInputDerivatives)(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                           const fmi2Integer order[], const fmi2Real value[])
{
    rbfnet_instance *in = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= RBFNET_N_MOTION || order[i] != 1) {
            log_msg(in, fmi2Error, "logStatusError",
                    "fmi2SetRealInputDerivatives: first derivatives of the motion inputs only (value reference %u, "
                    "order %d)", vr[i], order[i]);
            return fmi2Error;
        }
        in->d.deriv[vr[i]] = value[i];
    }
    return fmi2OK;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2GetRealOutputDerivatives)(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                            const fmi2Integer order[], fmi2Real value[])
{
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) return fmi2OK;
    log_msg(c, fmi2Error, "logStatusError", "output derivatives are not provided");
    return fmi2Error;
}

/* Commit the instant at t (its loads from the motion set there) and the ROM steps inside the
 * step, and advance to t + H; H must be a whole number of ROM steps. */
RBFNET_EXPORT fmi2Status FMI2(fmi2DoStep)(fmi2Component c, fmi2Real t, fmi2Real H, fmi2Boolean noSetPrior)
{
    rbfnet_instance *in = c;
    rbfnet_data *D = &in->d;
    (void)noSetPrior;
    if (D->mode != ST_STEP) {
        log_msg(in, fmi2Error, "logStatusError", "fmi2DoStep outside step mode (after initialization, before terminate)");
        return fmi2Error;
    }
    const double tol = 1e-9 * (fabs(D->t) > 1.0 ? fabs(D->t) : 1.0);
    if (fabs(t - D->t) > tol) {
        log_msg(in, fmi2Error, "logStatusError",
                "fmi2DoStep at t = %.17g s, but the FMU is at t = %.17g s (this FMU does not roll back; use "
                "fmi2SetFMUstate)", t, D->t);
        return fmi2Error;
    }
    const double dt = D->dt; /* the ROM step at the FMU's Mach number */
    const double steps = H / dt;
    const long N = (long)floor(steps + 0.5);
    if (!(H > 0) || N < 1 || fabs(steps - (double)N) > 1e-6) {
        log_msg(in, fmi2Error, "logStatusError",
                "fmi2DoStep: the communication step %.10g s is not a whole number of ROM steps (%.10g s%s): use "
                "%.10g s or a multiple of it", H, dt, RBFNET_ACROSS ? " at this Mach number: rom_step" : "", dt);
        return fmi2Error;
    }
    double mo[RBFNET_N_MOTION];
    for (long j = 0; j < N; j++) {
        fmi2Status s;
        if (j == 0) {
            s = ensure(in);
        } else {
            /* inside the step the motion follows the derivatives set for it (held without) */
            for (long i = 0; i < RBFNET_N_MOTION; i++) mo[i] = D->real[i] + (double)j * dt * D->deriv[i];
            s = evaluate(in, mo);
        }
        if (s != fmi2OK) return s;
        commit(D);
        D->fresh = 0;
        D->t = t + (double)(j + 1) * dt;
    }
    /* at t + H the motion inputs keep their values until the master sets them (the loads read
     * before then are those of the held motion); the derivatives were for this step */
    D->t = t + H;
    for (long i = 0; i < RBFNET_N_MOTION; i++) D->deriv[i] = 0.0;
    D->fresh = 0;
    return fmi2OK;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2CancelStep)(fmi2Component c)
{
    log_msg(c, fmi2Error, "logStatusError", "fmi2DoStep is synchronous: nothing to cancel");
    return fmi2Error;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2GetStatus)(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)c;
    if (s != fmi2DoStepStatus) return fmi2Discard;
    *value = fmi2OK;
    return fmi2OK;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2GetRealStatus)(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = ((rbfnet_instance *)c)->d.t;
    return fmi2OK;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2GetIntegerStatus)(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)c;
    (void)s;
    (void)value;
    return fmi2Discard;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2GetBooleanStatus)(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    if (s != fmi2Terminated) return fmi2Discard;
    *value = ((rbfnet_instance *)c)->d.mode == ST_TERMINATED;
    return fmi2OK;
}

RBFNET_EXPORT fmi2Status FMI2(fmi2GetStringStatus)(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)c;
    (void)s;
    (void)value;
    return fmi2Discard;
}


/* ---- rbfnet.rom.Stepper's entry points: the same step, outside FMI, on a caller's buffer ------- */
/* The caller (rbfnet/native.py) allocates rbfnet_stepper_size() bytes, aligned for doubles, one
 * buffer per run, and calls reset once, then step once per ROM step: no FMI state machine, no
 * communication points, the loads of each new instant committed as they are returned. */
typedef struct {
    rbfnet_data d;
    double work[2 * RBFNET_MAX_D + 2 * RBFNET_MAX_K]; /* as rbfnet_instance's */
} rbfnet_stepper;

RBFNET_EXPORT size_t rbfnet_stepper_size(void) { return sizeof(rbfnet_stepper); }

/* A fresh run at Mach number mach (a ROM of one condition ignores it), its first instant started
 * from the trim loads y0 ((p,) physical, the primary's) or, y0 NULL, from the map's steady state. */
RBFNET_EXPORT void rbfnet_stepper_reset(void *buf, double mach, const double *y0)
{
    rbfnet_stepper *s = buf;
    reset_data(&s->d);
    if (RBFNET_ACROSS) {
        s->d.real[VR_MACH] = mach;
        set_condition(&s->d, mach);
    }
    s->d.use_trim = y0 != NULL;
    for (long q = 0; y0 && q < RBFNET_P; q++) s->d.real[VR_TRIM + q] = y0[q];
    s->d.mode = ST_STEP;
}

/* The loads (p,) physical at the next instant (the first: steady) from the motion there, mo (6,):
 * theta, theta_dot, h, h_dot, theta_ddot, h_ddot (SI, radians; the last two read only where
 * RBFNET_N_MOTION is 6). Returns 0 and commits the instant, or the index + 1 of the ROM whose
 * loads left its bound (or are not finite), committing nothing. */
RBFNET_EXPORT int rbfnet_stepper_step(void *buf, const double *mo, double *loads)
{
    rbfnet_stepper *s = buf;
    int bad = rom_eval(&s->d, 0, mo, s->work);
    if (bad) return bad;
    for (long q = 0; q < RBFNET_P; q++) loads[q] = s->d.pend[0].loads[q];
    commit(&s->d);
    return 0;
}
