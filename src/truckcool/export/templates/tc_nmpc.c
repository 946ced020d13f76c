/*
 * tc_nmpc.c -- the NMPC step: a line-by-line port of truckcool.control.nmpc (controller.py,
 * solvers.py FastSQP, problem.py NMPCProblem), on the CasADi-generated cost, gradient and
 * Hessian (tc_nmpc_casadi.c) and DAQP's C solver (daqp/). Keep it in step with solvers.py:
 * the constants below are the same.
 */
#include <math.h>
#include <string.h>

#include "tc_nmpc.h"
#include "tc_nmpc_casadi.h"
#include "api.h"

#define ARMIJO_C 1e-4
#define MAX_BACKTRACKS 20
#define HESSIAN_REFRESH_RATIO 0.2
#define REGULARIZATION 1e-3
#define FEASIBILITY_TOL 1e-6
#define JACOBI_MAX_SWEEPS 100

#define NW TC_NMPC_NW
#define NC TC_NMPC_C
#define NR TC_NMPC_NRATE
#define NM (TC_NMPC_NW + TC_NMPC_NRATE)

/* Substep means of the 1 Hz preview (compressed rows of NMPCProblem.averaging). */
extern const int tc_nmpc_avg_row[TC_NMPC_NGRID + 1];
extern const int tc_nmpc_avg_col[];
extern const double tc_nmpc_avg_val[];

/* ---- the arena DAQP allocates from (tc_daqp_arena.h) */
static tc_nmpc_workspace *arena_ws = NULL;

void *tc_arena_malloc(size_t n) {
    tc_nmpc_workspace *ws = arena_ws;
    size_t need = (n + sizeof(double) - 1) / sizeof(double) * sizeof(double);
    void *p;
    if (ws == NULL || need > sizeof(ws->arena) - ws->arena_used) {
        if (ws != NULL) ws->arena_failed = 1;
        return NULL;
    }
    p = (unsigned char *)ws->arena + ws->arena_used;
    ws->arena_used += need;
    if (ws->arena_used > ws->arena_peak) ws->arena_peak = ws->arena_used;
    return p;
}

void *tc_arena_calloc(size_t count, size_t n) {
    void *p = tc_arena_malloc(count * n);
    if (p != NULL) memset(p, 0, count * n);
    return p;
}

void tc_arena_free(void *p) { (void)p; }

static DAQPSettings daqp_settings;

size_t tc_nmpc_workspace_size(void) { return sizeof(tc_nmpc_workspace); }

static int all_finite(const double *a, int n) {
    int i;
    for (i = 0; i < n; ++i)
        if (!isfinite(a[i])) return 0;
    return 1;
}

static double clip(double v, double lo, double hi) { return fmin(fmax(v, lo), hi); }

int tc_nmpc_init(tc_nmpc_workspace *ws, const tc_nmpc_settings *settings) {
    int a, j, r;
    if (ws == NULL) return -1;
    memset(ws, 0, sizeof(*ws));
    ws->s = settings != NULL ? *settings : tc_nmpc_default_settings;
    for (a = 0; a < 2; ++a) {
        ws->range_rpm[a] = ws->s.ub_rpm[a] - ws->s.lb_rpm[a];
        if (!(ws->range_rpm[a] > 0) || !(ws->s.rate_rpm[a] > 0)) return -1;
        ws->rate_w[a] = ws->s.rate_rpm[a] / ws->range_rpm[a];
    }
    /* rows w_j - w_{j-1}, j = 1..c-1, fan then pump (problem.rate_matrix) */
    for (j = 1, r = 0; j < NC; ++j)
        for (a = 0; a < 2; ++a, ++r) {
            ws->a_rate[r * NW + 2 * j + a] = 1.0;
            ws->a_rate[r * NW + 2 * (j - 1) + a] = -1.0;
        }
    daqp_default_settings(&daqp_settings);
    tc_nmpc_reset(ws);
    return 0;
}

void tc_nmpc_reset(tc_nmpc_workspace *ws) {
    ws->has_plan = 0;
    ws->failures_in_row = 0;
    ws->hessian_evaluations = 0;
}

/* ---- NMPCProblem: scaling, bounds, projection, feasibility */
static void first_move_box(tc_nmpc_workspace *ws, const double last[2]) {
    int a, i;
    for (i = 0; i < NW; ++i) {
        ws->lbw[i] = 0.0;
        ws->ubw[i] = 1.0;
    }
    for (a = 0; a < 2; ++a) {
        double lo = fmax(ws->s.lb_rpm[a], last[a] - ws->s.rate_rpm[a]);
        double hi = fmin(ws->s.ub_rpm[a], last[a] + ws->s.rate_rpm[a]);
        if (lo > hi) lo = hi = clip(last[a], ws->s.lb_rpm[a], ws->s.ub_rpm[a]);
        ws->lbw[a] = (lo - ws->s.lb_rpm[a]) / ws->range_rpm[a];
        ws->ubw[a] = (hi - ws->s.lb_rpm[a]) / ws->range_rpm[a];
    }
}

static void project(const tc_nmpc_workspace *ws, const double *w_in, double *w) {
    int a, j;
    for (a = 0; a < 2; ++a) w[a] = clip(w_in[a], ws->lbw[a], ws->ubw[a]);
    for (j = 1; j < NC; ++j)
        for (a = 0; a < 2; ++a) {
            int k = 2 * j + a;
            w[k] = clip(w_in[k], fmax(ws->lbw[k], w[k - 2] - ws->rate_w[a]),
                        fmin(ws->ubw[k], w[k - 2] + ws->rate_w[a]));
        }
}

static int is_feasible(const tc_nmpc_workspace *ws, const double *w, double tol) {
    int i, j;
    if (!all_finite(w, NW)) return 0;
    for (i = 0; i < NW; ++i)
        if (!(w[i] >= ws->lbw[i] - tol && w[i] <= ws->ubw[i] + tol)) return 0;
    for (i = 0; i < NR; ++i) {
        double aw = 0.0;
        for (j = 0; j < NW; ++j) aw += ws->a_rate[i * NW + j] * w[j];
        if (!(fabs(aw) <= ws->rate_w[i % 2] + tol)) return 0;
    }
    return 1;
}

static void to_w(const tc_nmpc_workspace *ws, const double *moves_rpm, double *w) {
    int i;
    for (i = 0; i < NW; ++i) w[i] = (moves_rpm[i] - ws->s.lb_rpm[i % 2]) / ws->range_rpm[i % 2];
}

static void disturbance_grid(tc_nmpc_workspace *ws, const double *d, const double *preview,
                             int n_rows) {
    int k, q, ch;
    for (k = 0; k < TC_NMPC_NGRID; ++k)
        for (ch = 0; ch < TC_NMPC_ND; ++ch) {
            double s = 0.0;
            for (q = tc_nmpc_avg_row[k]; q < tc_nmpc_avg_row[k + 1]; ++q) {
                int r = tc_nmpc_avg_col[q];
                double v = n_rows == 0 ? d[ch]
                           : preview[(r < n_rows ? r : n_rows - 1) * TC_NMPC_ND + ch];
                s += tc_nmpc_avg_val[q] * v;
            }
            ws->grid[k * TC_NMPC_ND + ch] = s;  /* column k of the (5, p n_sub) grid */
        }
}

/* ---- generated functions: (w, x0, d, p, q) -> outputs */
static int call(tc_nmpc_workspace *ws, int (*f)(const double **, double **, int *, double *, int),
                const double *w, const double *x0, double *o0, double *o1, double *o2) {
    ws->arg[0] = w;
    ws->arg[1] = x0;
    ws->arg[2] = ws->grid;
    ws->arg[3] = ws->s.p_circuit;
    ws->arg[4] = ws->s.q_settings;
    ws->res[0] = o0;
    ws->res[1] = o1;
    ws->res[2] = o2;
    return f(ws->arg, ws->res, ws->iw, ws->work, 0);
}

/* ---- _positive_definite: b if chol(b - floor I) exists, else eigenvalues floored */
static int cholesky_ok(const double *b, double shift, double *l) {
    int i, j, k;
    for (j = 0; j < NW; ++j) {
        double s = b[j * NW + j] - shift;
        for (k = 0; k < j; ++k) s -= l[j * NW + k] * l[j * NW + k];
        if (!(s > 0)) return 0;
        l[j * NW + j] = sqrt(s);
        for (i = j + 1; i < NW; ++i) {
            double t = b[i * NW + j];
            for (k = 0; k < j; ++k) t -= l[i * NW + k] * l[j * NW + k];
            l[i * NW + j] = t / l[j * NW + j];
        }
    }
    return 1;
}

/* Cyclic Jacobi: a (symmetric, destroyed) -> eigenvalues on its diagonal, vectors in v. */
static int jacobi(double *a, double *v) {
    int i, j, k, sweep;
    for (i = 0; i < NW * NW; ++i) v[i] = 0.0;
    for (i = 0; i < NW; ++i) v[i * NW + i] = 1.0;
    for (sweep = 0; sweep < JACOBI_MAX_SWEEPS; ++sweep) {
        double off = 0.0, norm = 0.0;
        for (i = 0; i < NW; ++i)
            for (j = 0; j < NW; ++j) {
                norm += a[i * NW + j] * a[i * NW + j];
                if (i != j) off += a[i * NW + j] * a[i * NW + j];
            }
        if (!isfinite(norm)) return 0;
        if (off <= 1e-30 * norm) return 1;
        for (i = 0; i < NW - 1; ++i)
            for (j = i + 1; j < NW; ++j) {
                double apq = a[i * NW + j], theta, t, c, s;
                if (apq == 0.0) continue;
                theta = (a[j * NW + j] - a[i * NW + i]) / (2.0 * apq);
                t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
                c = 1.0 / sqrt(t * t + 1.0);
                s = t * c;
                for (k = 0; k < NW; ++k) {  /* columns i, j */
                    double aki = a[k * NW + i], akj = a[k * NW + j];
                    a[k * NW + i] = c * aki - s * akj;
                    a[k * NW + j] = s * aki + c * akj;
                }
                for (k = 0; k < NW; ++k) {  /* rows i, j */
                    double aik = a[i * NW + k], ajk = a[j * NW + k];
                    a[i * NW + k] = c * aik - s * ajk;
                    a[j * NW + k] = s * aik + c * ajk;
                }
                for (k = 0; k < NW; ++k) {
                    double vki = v[k * NW + i], vkj = v[k * NW + j];
                    v[k * NW + i] = c * vki - s * vkj;
                    v[k * NW + j] = s * vki + c * vkj;
                }
            }
    }
    return 0;
}

static int positive_definite(tc_nmpc_workspace *ws) {
    int i, j, k;
    double dmax = 0.0, floor_;
    double *b = ws->hpd;
    for (i = 0; i < NW; ++i)
        for (j = 0; j < NW; ++j) b[i * NW + j] = 0.5 * (ws->h[i * NW + j] + ws->h[j * NW + i]);
    for (i = 0; i < NW; ++i) dmax = fmax(dmax, fabs(b[i * NW + i]));
    floor_ = REGULARIZATION * fmax(1.0, dmax * 1e-6);
    if (cholesky_ok(b, floor_, ws->eig_a)) return 0;
    memcpy(ws->eig_a, b, sizeof(ws->eig_a));
    if (!jacobi(ws->eig_a, ws->eig_v)) return TC_NMPC_FAIL_EIGEN;
    for (i = 0; i < NW; ++i)
        for (j = 0; j < NW; ++j) {
            double s = 0.0;
            for (k = 0; k < NW; ++k)
                s += ws->eig_v[i * NW + k] * fmax(ws->eig_a[k * NW + k], floor_)
                     * ws->eig_v[j * NW + k];
            b[i * NW + j] = s;
        }
    return 0;
}

static int eval_hessian(tc_nmpc_workspace *ws, const double *w, const double *x0, double *j,
                        double *g) {
    if (call(ws, nmpc_sqp, w, x0, j, g, ws->h)) return TC_NMPC_FAIL_EVALUATION;
    if (!all_finite(j, 1) || !all_finite(g, NW) || !all_finite(ws->h, NW * NW))
        return TC_NMPC_FAIL_NONFINITE;
    ws->hessian_evaluations++;
    return 0;
}

static int solve_qp(tc_nmpc_workspace *ws) {
    DAQPProblem qp;
    DAQPResult res;
    memset(&res, 0, sizeof(res));
    qp.n = NW;
    qp.m = NM;
    qp.ms = NW;
    qp.H = ws->hpd;
    qp.f = ws->g;
    qp.A = ws->a_rate;
    qp.bupper = ws->upper;
    qp.blower = ws->lower;
    qp.sense = ws->sense;
    qp.break_points = NULL;
    qp.nh = 0;
    qp.problem_type = 0;
    res.x = ws->step;
    res.lam = ws->lam;
    ws->arena_used = 0;
    ws->arena_failed = 0;
    arena_ws = ws;
    daqp_quadprog(&res, &qp, &daqp_settings);
    arena_ws = NULL;
    if (ws->arena_failed) return TC_NMPC_FAIL_ARENA;
    if (res.exitflag < 1 || !all_finite(ws->step, NW)) return TC_NMPC_FAIL_QP;
    return 0;
}

/* FastSQP.solve; returns 0 or a TC_NMPC_FAIL_* code; *converged, *iterations. */
static int sqp(tc_nmpc_workspace *ws, const double *x0, int *iterations, int *converged) {
    int it, i, err, backtracks;
    double j, last_step = INFINITY;
    double *w = ws->w;
    project(ws, ws->guess, w);
    if ((err = eval_hessian(ws, w, x0, &j, ws->g))) return err;
    for (it = 1; it <= ws->s.sqp_max_iter; ++it) {
        double size = 0.0, slope = 0.0, alpha = 1.0, j_new;
        for (i = 0; i < NR; ++i) {
            double aw = 0.0;
            int k;
            for (k = 0; k < NW; ++k) aw += ws->a_rate[i * NW + k] * w[k];
            ws->upper[NW + i] = ws->rate_w[i % 2] - aw;
            ws->lower[NW + i] = -ws->rate_w[i % 2] - aw;
        }
        for (i = 0; i < NW; ++i) {
            ws->upper[i] = ws->ubw[i] - w[i];
            ws->lower[i] = ws->lbw[i] - w[i];
        }
        if ((err = positive_definite(ws))) return err;
        if ((err = solve_qp(ws))) return err;
        for (i = 0; i < NW; ++i) size = fmax(size, fabs(ws->step[i]));
        if (size <= ws->s.sqp_tol) {
            for (i = 0; i < NW; ++i) w[i] += ws->step[i];
            ws->j_out = j;
            *iterations = it;
            *converged = 1;
            return 0;
        }
        for (i = 0; i < NW; ++i) slope += ws->g[i] * ws->step[i];
        for (i = 0; i < NW; ++i) ws->w_new[i] = w[i] + ws->step[i];
        if (call(ws, nmpc_grad, ws->w_new, x0, &j_new, ws->g_new, NULL))
            return TC_NMPC_FAIL_EVALUATION;
        if (!all_finite(&j_new, 1) || !all_finite(ws->g_new, NW)) return TC_NMPC_FAIL_NONFINITE;
        backtracks = 0;
        while (!(isfinite(j_new) && j_new <= j + ARMIJO_C * alpha * slope)) {
            if (++backtracks > MAX_BACKTRACKS) return TC_NMPC_FAIL_LINESEARCH;
            alpha *= 0.5;
            for (i = 0; i < NW; ++i) ws->w_new[i] = w[i] + alpha * ws->step[i];
            if (call(ws, nmpc_cost, ws->w_new, x0, &j_new, NULL, NULL))
                return TC_NMPC_FAIL_EVALUATION;
        }
        if (backtracks || (it > 1 && size > HESSIAN_REFRESH_RATIO * last_step))
            if ((err = eval_hessian(ws, ws->w_new, x0, &j_new, ws->g_new))) return err;
        memcpy(w, ws->w_new, sizeof(ws->w_new));
        memcpy(ws->g, ws->g_new, sizeof(ws->g_new));
        j = j_new;
        last_step = size;
    }
    ws->j_out = j;
    *iterations = ws->s.sqp_max_iter;
    *converged = 0;
    return 0;
}

/* ---- NMPCController: warm start, fallbacks */
static void warm_start(const double *plan, double *guess) {
    int j;
    if (NC < 3) {
        for (j = 0; j < NC; ++j) {
            int src = j + 1 < NC ? j + 1 : NC - 1;
            guess[2 * j] = plan[2 * src];
            guess[2 * j + 1] = plan[2 * src + 1];
        }
        return;
    }
    /* moves 1..c-2 up by one, then the old move before the tail, then the tail */
    for (j = 0; j < NC - 2; ++j) {
        guess[2 * j] = plan[2 * (j + 1)];
        guess[2 * j + 1] = plan[2 * (j + 1) + 1];
    }
    for (j = NC - 2; j < NC; ++j) {
        guess[2 * j] = plan[2 * j];
        guess[2 * j + 1] = plan[2 * j + 1];
    }
}

static int fallback(tc_nmpc_workspace *ws, const double last[2], double *w) {
    int j, a;
    double moves[NW];
    ws->failures_in_row++;
    if (ws->has_plan && ws->failures_in_row < NC) {
        for (j = 0; j < NC; ++j)
            for (a = 0; a < 2; ++a)
                moves[2 * j + a] = ws->plan[2 * (j + 1 < NC ? j + 1 : NC - 1) + a];
        project(ws, moves, w);
        return TC_NMPC_FALLBACK_SHIFTED;
    }
    for (j = 0; j < NC; ++j)
        for (a = 0; a < 2; ++a)
            moves[2 * j + a] = fmin(ws->s.ub_rpm[a],
                                    clip(last[a], ws->s.lb_rpm[a], ws->s.ub_rpm[a])
                                    + (j + 1) * ws->s.rate_rpm[a]);
    to_w(ws, moves, moves);
    project(ws, moves, w);
    return TC_NMPC_FALLBACK_SAFE;
}

int tc_nmpc_step(tc_nmpc_workspace *ws, const double x[TC_NMPC_NX], const double d[TC_NMPC_ND],
                 const double *preview, int n_rows, const double last_in[2], double cmd[2],
                 tc_nmpc_info *info) {
    double last[2], wplan[NW], moves[NW];
    int a, j, status, failure = 0, iterations = 0, converged = 0;
    if (ws == NULL || x == NULL || last_in == NULL || cmd == NULL || n_rows < 0
        || (n_rows == 0 && d == NULL) || (n_rows > 0 && preview == NULL))
        return TC_NMPC_BAD_ARGUMENT;
    last[0] = last_in[0];
    last[1] = last_in[1];
    if (!all_finite(last, 2)) {
        last[0] = ws->s.lb_rpm[0];
        last[1] = ws->s.lb_rpm[1];
    }
    first_move_box(ws, last);
    if (ws->has_plan) {
        warm_start(ws->plan, ws->guess);
    } else {
        for (j = 0; j < NC; ++j)
            for (a = 0; a < 2; ++a)
                moves[2 * j + a] = clip(last[a], ws->s.lb_rpm[a], ws->s.ub_rpm[a]);
        to_w(ws, moves, ws->guess);
    }
    disturbance_grid(ws, d, preview, n_rows);
    if (!all_finite(x, TC_NMPC_NX) || !all_finite(ws->grid, TC_NMPC_ND * TC_NMPC_NGRID))
        failure = TC_NMPC_FAIL_MEASUREMENT;
    if (!failure) failure = sqp(ws, x, &iterations, &converged);
    if (!failure) {
        project(ws, ws->w, wplan);
        if (!is_feasible(ws, ws->w, FEASIBILITY_TOL)) failure = TC_NMPC_FAIL_INFEASIBLE;
    }
    if (failure) {
        status = fallback(ws, last, wplan);
        iterations = 0;
    } else {
        ws->failures_in_row = 0;
        status = converged ? TC_NMPC_SOLVED : TC_NMPC_MAX_ITER;
    }
    memcpy(ws->plan, wplan, sizeof(wplan));
    ws->has_plan = 1;
    for (a = 0; a < 2; ++a) cmd[a] = ws->s.lb_rpm[a] + wplan[a] * ws->range_rpm[a];
    if (info != NULL) {
        info->status = status;
        info->failure = failure;
        info->iterations = iterations;
        info->hessian_evaluations = ws->hessian_evaluations;
        info->failures_in_row = ws->failures_in_row;
        info->cost = failure ? NAN : ws->j_out;
        info->arena_peak_bytes = ws->arena_peak;
    }
    return status;
}
