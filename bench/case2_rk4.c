/*
 * case2_rk4.c -- a plain C99 baseline for auvctl's Case-2 closed loop (bench/bench_engine.py).
 *
 * The same closed-loop right-hand side as auvctl (controller neso_backstepping), translated from
 *   auvctl/simulation.py                  closed_loop_rhs
 *   auvctl/physics/trajectory.py                  trajectory_eval (LINE / ARC table rows)
 *   auvctl/physics/disturbances.py                disturbance_eval (CONSTANT / STEP / SINUSOID / MODEL_UNCERTAINTY rows)
 *   auvctl/physics/guidance.py                    guidance_eval, wrap_angle
 *   auvctl/controllers/neso_backstepping.py  backstepping_law, neso_backstepping_rhs
 *   auvctl/physics/neso.py, auvctl/physics/command_filter.py, auvctl/physics/saturation.py, auvctl/vehicles/paper.py (plant_rhs)
 * integrated with classical RK4 at a step <= h, equal within each segment, restarted at each
 * segment (trajectory join) with the trajectory piece fixed per segment, as auvctl.kernels.rk4_run.
 * Expressions keep Python's operand order so that, compiled without FP contraction (-std=c99 turns
 * GCC's default -ffp-contract=fast off), the arithmetic is the same as auvctl's.
 *
 * Every number of the scenario comes from the input file that bench_engine.py writes from
 * auvctl.simulation.ClosedLoop: the initial state, the trajectory and disturbance tables, the
 * vehicle / actuator / guidance / controller parameter arrays (with the controller's kp indices by
 * name), the step h and the segments (t0, t1, piece). Nothing of the scenario is hard-coded here;
 * only the packing order of the vehicle (M1..a23), actuator (c1..tau2_max) and guidance (kx, ky,
 * u_min) arrays and the state order are, and bench_engine.py checks those against auvctl.
 *
 * Usage:
 *   case2_rk4 INPUT                 integrate; print the final state (23 x %.17g), n_rhs, n_steps, time
 *   case2_rk4 INPUT probe PROBES    print dX/dt at each probe (t, piece, X) of the file PROBES
 */

#define _POSIX_C_SOURCE 199309L /* clock_gettime under -std=c99 */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define N_PLANT 8
#define N_CTRL 15
#define N_STATE (N_PLANT + N_CTRL)
#define MAX_ROWS 256
#define MAX_SEGS 4096
#define N_SIG 24 /* GUIDANCE_SIGNALS (10) + controller signals (14) */

/* auvctl/physics/lumped.py: packed vehicle and actuator parameters */
enum { M1, M2, M3, XU, YV, NR, A12, A13, A23 };
enum { C1, C2, TAU1_MAX, TAU2_MAX };
/* auvctl/physics/guidance.py: parameters and outputs */
enum { KX, KY, U_MIN };
enum { XE, YE, POS_ERR, U_D, U_D_DOT, GAMMA_D, GAMMA_D_DOT, GAMMA_E, BETA, U_E };
/* auvctl/physics/trajectory.py, auvctl/physics/disturbances.py: table codes */
#define LINE 0.0
#define SURGE 0.0
#define CONSTANT 0.0
#define STEP 1.0
#define SINUSOID 2.0
#define MODEL_UNCERTAINTY 3.0

/* Controller parameter indices into kp, read by name from the input file. */
enum {
    P_XI, P_WN, P_HM, P_HR, P_KR, P_K1, P_K2, P_K3, P_K4, P_K5,
    P_G, P_KTH, P_K11, P_K12, P_K21, P_K22,
    P_BETA_DOT_IN_RS, P_IMPLICIT_D_TERM, P_NESO1_M1_SCALING, N_KPIDX
};
static const char *KP_NAMES[N_KPIDX] = {
    "xi", "wn", "H_M", "H_R", "kr", "k1", "k2", "k3", "k4", "k5",
    "g", "kth", "k11", "k12", "k21", "k22",
    "beta_dot_in_rs", "implicit_d_term", "neso1_m1_scaling",
};

typedef struct {
    double x0[N_STATE];
    int n_traj;
    double traj[MAX_ROWS][8];
    int n_dist;
    double dist[MAX_ROWS][5];
    double vp_plant[9], vp_model[9], ap[4], gp[3];
    int n_kp;
    double kp[MAX_ROWS];
    int kpidx[N_KPIDX];
    double h;
    int n_seg;
    double seg_t0[MAX_SEGS], seg_t1[MAX_SEGS];
    int seg_piece[MAX_SEGS];
} Problem;

static Problem P;

/* ------------------------------------------------------------------------------------------ */
/* auvctl/physics/saturation.py */

static double sat(double z, double limit)
{
    if (z > limit) return limit;
    if (z < -limit) return -limit;
    return z;
}

static double smooth_sat(double z, double amplitude) { return amplitude * tanh(z / amplitude); }

/* auvctl/physics/guidance.py: Python's float modulo (sign of the divisor), then the wrap to [-pi, pi). */
static double py_fmod(double a, double b)
{
    double m = fmod(a, b);
    if (m != 0.0) {
        if ((b < 0.0) != (m < 0.0)) m += b;
    } else {
        m = copysign(0.0, b);
    }
    return m;
}

static double wrap_angle(double a)
{
    const double pi = 3.141592653589793;
    return py_fmod(a + pi, 2.0 * pi) - pi;
}

/* ------------------------------------------------------------------------------------------ */
/* auvctl/physics/trajectory.py */

static void trajectory_eval(double t, int k, double *out)
{
    const double *row = P.traj[k];
    double tau = t - row[1];
    if (row[0] == LINE) {
        double vx = row[5], vy = row[6];
        out[0] = row[3] + vx * tau;
        out[1] = row[4] + vy * tau;
        out[2] = vx;
        out[3] = vy;
        out[4] = 0.0;
        out[5] = 0.0;
    } else {
        double radius = row[5];
        double w = row[7];
        double theta = row[6] + w * tau;
        double c = cos(theta), s = sin(theta);
        out[0] = row[3] + radius * c;
        out[1] = row[4] + radius * s;
        out[2] = -radius * w * s;
        out[3] = radius * w * c;
        out[4] = -radius * w * w * c;
        out[5] = -radius * w * w * s;
    }
}

/* ------------------------------------------------------------------------------------------ */
/* auvctl/physics/disturbances.py */

static void disturbance_eval(double t, const double *xp, const double *vp, double *d1_out, double *d2_out)
{
    double u = xp[3], v = xp[4], r = xp[5];
    double d1 = 0.0, d2 = 0.0;
    for (int i = 0; i < P.n_dist; i++) {
        const double *row = P.dist[i];
        double kind = row[1], d;
        if (kind == CONSTANT) {
            d = row[2];
        } else if (kind == STEP) {
            d = t >= row[3] ? row[2] : 0.0;
        } else if (kind == SINUSOID) {
            d = row[2] * sin(row[3] * t + row[4]);
        } else if (kind == MODEL_UNCERTAINTY) {
            if (row[0] == SURGE) {
                d = row[2] * vp[M1] * (-vp[XU] * u + vp[A23] * v * r);
            } else {
                double a_uv = row[3] == 0.0 ? vp[A23] : vp[A12];
                d = row[2] * vp[M3] * (-vp[NR] * r + a_uv * u * v);
            }
        } else {
            continue;
        }
        if (row[0] == SURGE) d1 += d;
        else d2 += d;
    }
    *d1_out = d1;
    *d2_out = d2;
}

/* ------------------------------------------------------------------------------------------ */
/* auvctl/physics/guidance.py */

static void guidance_eval(const double *xp, const double *ref, const double *gp, const double *vp, double *out)
{
    double x = xp[0], y = xp[1], psi = xp[2], u = xp[3], v = xp[4], r = xp[5];
    double kx = gp[KX], ky = gp[KY], u_min = gp[U_MIN];
    double xe = x - ref[0];
    double ye = y - ref[1];
    double c = cos(psi), s = sin(psi);
    double xe_dot = u * c - v * s - ref[2];
    double ye_dot = u * s + v * c - ref[3];
    double tx = tanh(xe), ty = tanh(ye);
    double xd_dot = -kx * tx + ref[2];
    double yd_dot = -ky * ty + ref[3];
    double xd_ddot = -kx * (1.0 - tx * tx) * xe_dot + ref[4];
    double yd_ddot = -ky * (1.0 - ty * ty) * ye_dot + ref[5];
    double v_dot = vp[M2] * (-vp[YV] * v - vp[A13] * u * r);
    double speed2 = xd_dot * xd_dot + yd_dot * yd_dot;
    double s_u = speed2 - v * v;
    double u_d, u_d_dot;
    if (s_u > u_min * u_min) {
        u_d = sqrt(s_u);
        u_d_dot = (xd_dot * xd_ddot + yd_dot * yd_ddot - v * v_dot) / u_d;
    } else {
        u_d = u_min;
        u_d_dot = 0.0;
    }
    double gamma_d = atan2(yd_dot, xd_dot);
    double gamma_d_dot = speed2 > 1e-12 ? (xd_dot * yd_ddot - yd_dot * xd_ddot) / speed2 : 0.0;
    double beta = atan2(v, u);
    out[XE] = xe;
    out[YE] = ye;
    out[POS_ERR] = hypot(xe, ye);
    out[U_D] = u_d;
    out[U_D_DOT] = u_d_dot;
    out[GAMMA_D] = gamma_d;
    out[GAMMA_D_DOT] = gamma_d_dot;
    out[GAMMA_E] = wrap_angle(psi + beta - gamma_d);
    out[BETA] = beta;
    out[U_E] = u - u_d;
}

/* ------------------------------------------------------------------------------------------ */
/* auvctl/physics/command_filter.py, auvctl/physics/neso.py */

static void command_filter_rhs(double alpha, double zeta1, double zeta2, double xi, double wn,
                               double amp_M, double amp_R, double *d1, double *d2)
{
    double two_xi_wn = 2.0 * xi * wn;
    double rate_cmd = wn * wn / two_xi_wn * (smooth_sat(alpha, amp_M) - zeta1);
    *d1 = zeta2;
    *d2 = two_xi_wn * (smooth_sat(rate_cmd, amp_R) - zeta2);
}

static double implicit_tau(double a, double m, double limit)
{
    if (fabs(a) <= limit) return a;
    return (a + (m - 1.0) * copysign(limit, a)) / m;
}

/* ------------------------------------------------------------------------------------------ */
/* auvctl/controllers/neso_backstepping.py: backstepping_law with the filter/compensator states
 * at xc[4..14] (offset o = 4), then NESO1 / NESO2 for xc[0..3]. */

static void neso_backstepping_rhs(const double *xp, const double *ref, const double *vp, const double *ap,
                                  const double *gp, const double *kp, const double *xc, double *cmd,
                                  double *dxc, double *sig)
{
    const int *I = P.kpidx;
    const int o = 4;
    double x11h = xc[0], d1h = xc[1], x21h = xc[2], d2h = xc[3];

    /* backstepping_law */
    double kr = kp[I[P_KR]], k1 = kp[I[P_K1]], k2 = kp[I[P_K2]], k3 = kp[I[P_K3]], k4 = kp[I[P_K4]],
           k5 = kp[I[P_K5]];
    double xi = kp[I[P_XI]], wn = kp[I[P_WN]], amp_M = kp[I[P_HM]], amp_R = kp[I[P_HR]];
    int beta_dot_in_rs = kp[I[P_BETA_DOT_IN_RS]] != 0.0;
    int implicit_d_term = kp[I[P_IMPLICIT_D_TERM]] != 0.0;
    guidance_eval(xp, ref, gp, vp, sig);
    double u = xp[3], v = xp[4], r = xp[5], u1 = xp[6], u2 = xp[7];
    double u_e = sig[U_E];
    double u_d_dot = sig[U_D_DOT];
    double gamma_e = sig[GAMMA_E];
    double alpha1c = xc[o], alpha1c_dot = xc[o + 1];
    double alpha2c = xc[o + 2], alpha2c_dot = xc[o + 3];
    double alpha3c = xc[o + 4], alpha3c_dot = xc[o + 5];
    double xi1 = xc[o + 6], xi2 = xc[o + 7], xi3 = xc[o + 8], xi4 = xc[o + 9], xi5 = xc[o + 10];
    double m1 = vp[M1], m3 = vp[M3], c1 = ap[C1], c2 = ap[C2];

    /* Surge loop, eqs. (29)-(38). */
    double f_u = m1 * (-vp[XU] * u + vp[A23] * v * r);
    double alpha1co = (-k1 * u_e - f_u - m1 * d1h + u_d_dot) / m1;
    double z1 = u1 - alpha1c;
    double v1 = u_e - xi1;
    double tau1 = c1 * u1 - k2 * z1 + alpha1c_dot - m1 * v1;
    if (implicit_d_term) tau1 = implicit_tau(tau1, m1, ap[TAU1_MAX]);
    double D1 = sat(tau1, ap[TAU1_MAX]) - tau1;
    dxc[o + 6] = -k1 * xi1 + m1 * (alpha1c - alpha1co) + m1 * xi2;
    dxc[o + 7] = -k2 * xi2 + D1;

    /* Yaw loop, eqs. (30), (46)-(57). */
    double r_s = -kr * gamma_e + sig[GAMMA_D_DOT];
    if (beta_dot_in_rs) {
        double u_dot = m1 * (-vp[XU] * u + vp[A23] * v * r + u1 + d1h);
        double v_dot = vp[M2] * (-vp[YV] * v - vp[A13] * u * r);
        double speed2 = u * u + v * v;
        if (speed2 > 1e-12) r_s -= (u * v_dot - v * u_dot) / speed2;
    }
    double v_s = -vp[A13] * u * r_s / vp[YV];
    double v_c = v - v_s;
    double r_c = r - r_s;
    double u_min = gp[U_MIN];
    double u_g = fabs(u) >= u_min ? u : copysign(u_min, u);
    double g_v = -vp[M2] * vp[YV];
    double g_r = -vp[M2] * vp[A13] * u_g;
    double alpha2co = -(k3 + g_v) * v_c / g_r;
    double z2 = r_c - alpha2c;
    double v3 = v_c - xi3;
    double f_r = m3 * (-vp[NR] * r + vp[A12] * u * v);
    double alpha3co = (-k4 * z2 - f_r - m3 * d2h + alpha2c_dot - g_r * v3) / m3;
    double z3 = u2 - alpha3c;
    double v4 = z2 - xi4;
    double tau2 = c2 * u2 - k5 * z3 + alpha3c_dot - m3 * v4;
    if (implicit_d_term) tau2 = implicit_tau(tau2, m3, ap[TAU2_MAX]);
    double D2 = sat(tau2, ap[TAU2_MAX]) - tau2;
    dxc[o + 8] = -k3 * xi3 + g_r * (alpha2c - alpha2co) + g_r * xi4;
    dxc[o + 9] = -k4 * xi4 + m3 * (alpha3c - alpha3co) + m3 * xi5;
    dxc[o + 10] = -k5 * xi5 + D2;

    /* Command integral filters, eq. (23). */
    command_filter_rhs(alpha1co, alpha1c, alpha1c_dot, xi, wn, amp_M, amp_R, &dxc[o], &dxc[o + 1]);
    command_filter_rhs(alpha2co, alpha2c, alpha2c_dot, xi, wn, amp_M, amp_R, &dxc[o + 2], &dxc[o + 3]);
    command_filter_rhs(alpha3co, alpha3c, alpha3c_dot, xi, wn, amp_M, amp_R, &dxc[o + 4], &dxc[o + 5]);
    cmd[0] = tau1;
    cmd[1] = tau2;
    /* (the law's logged signals r_s ... D2 are not needed here) */

    /* NESO1 / NESO2, eqs. (12)-(13). */
    double T = xp[6], tau_r = xp[7];
    double g = kp[I[P_G]], kth = kp[I[P_KTH]];
    double f_u_plus_T = vp[M1] * (-vp[XU] * u + vp[A23] * v * r + T);
    {
        double x11t = x11h - u_e;
        double gain = kp[I[P_NESO1_M1_SCALING]] != 0.0 ? vp[M1] : 1.0;
        dxc[0] = gain * d1h - g * kp[I[P_K11]] * x11t + f_u_plus_T - u_d_dot;
        dxc[1] = -g * kp[I[P_K12]] * tanh(g * kth * x11t);
    }
    {
        double m_uv_plus_tau = vp[M3] * (vp[A12] * u * v + tau_r);
        double x21t = x21h - r;
        dxc[2] = -vp[M3] * vp[NR] * x21h + vp[M3] * d2h + m_uv_plus_tau - g * kp[I[P_K21]] * x21t;
        dxc[3] = -g * kp[I[P_K22]] * tanh(g * kth * x21t);
    }
}

/* ------------------------------------------------------------------------------------------ */
/* auvctl/physics/lumped.py */

static void plant_rhs(const double *xp, double tau1, double tau2, double d1, double d2, const double *vp,
                      const double *ap, double *dxp)
{
    double psi = xp[2], u = xp[3], v = xp[4], r = xp[5], T = xp[6], tau_r = xp[7];
    double c = cos(psi), s = sin(psi);
    dxp[0] = u * c - v * s;
    dxp[1] = u * s + v * c;
    dxp[2] = r;
    dxp[3] = vp[M1] * (-vp[XU] * u + vp[A23] * v * r + T + d1);
    dxp[4] = vp[M2] * (-vp[YV] * v - vp[A13] * u * r);
    dxp[5] = vp[M3] * (-vp[NR] * r + vp[A12] * u * v + tau_r + d2);
    dxp[6] = -ap[C1] * T + sat(tau1, ap[TAU1_MAX]);
    dxp[7] = -ap[C2] * tau_r + sat(tau2, ap[TAU2_MAX]);
}

/* auvctl/simulation.py: the plant's model (vp_plant) for the disturbances and the plant, the
 * controller's nominal model (vp_model) for the controller. */
static long n_rhs = 0;

static void closed_loop_rhs(double t, const double *X, int k, double *dX)
{
    double ref[6], cmd[2], sig[N_SIG], d1, d2;
    n_rhs++;
    trajectory_eval(t, k, ref);
    neso_backstepping_rhs(X, ref, P.vp_model, P.ap, P.gp, P.kp, X + N_PLANT, cmd, dX + N_PLANT, sig);
    disturbance_eval(t, X, P.vp_plant, &d1, &d2);
    plant_rhs(X, cmd[0], cmd[1], d1, d2, P.vp_plant, P.ap, dX);
}

/* ------------------------------------------------------------------------------------------ */
/* auvctl/engine/kernels.py: rk4_step, rk4_run (without the logging).
 * auvctl writes each update with kernels.combine, out = x + a1 v1 + a2 v2 + a3 v3 + a4 v4 evaluated
 * left to right: the stages as x + (h/2) k1 (+ 0 k1 + 0 k1 + 0 k1, which changes no finite value)
 * and the step as x + (h/6) k1 + (h/3) k2 + (h/3) k3 + (h/6) k4 (not x + h/6 (k1 + 2 k2 + 2 k3 + k4),
 * which rounds differently). */

static void rk4_step(double t, const double *x, double h, int k, double *out)
{
    double k1[N_STATE], k2[N_STATE], k3[N_STATE], k4[N_STATE], xt[N_STATE];
    double half = 0.5 * h, sixth = h / 6.0, third = h / 3.0;
    int i;
    closed_loop_rhs(t, x, k, k1);
    for (i = 0; i < N_STATE; i++) xt[i] = x[i] + half * k1[i];
    closed_loop_rhs(t + half, xt, k, k2);
    for (i = 0; i < N_STATE; i++) xt[i] = x[i] + half * k2[i];
    closed_loop_rhs(t + half, xt, k, k3);
    for (i = 0; i < N_STATE; i++) xt[i] = x[i] + h * k3[i];
    closed_loop_rhs(t + h, xt, k, k4);
    for (i = 0; i < N_STATE; i++) out[i] = x[i] + sixth * k1[i] + third * k2[i] + third * k3[i] + sixth * k4[i];
}

/* Returns 0, or 1 if the state became non-finite (its time in *fail_t). */
static int rk4_run(double *x, long *n_steps, double *fail_t)
{
    double xs[N_STATE];
    for (int s = 0; s < P.n_seg; s++) {
        double t0 = P.seg_t0[s], t1 = P.seg_t1[s];
        int piece = P.seg_piece[s];
        long m = (long)ceil((t1 - t0) / P.h - 1e-9); /* as auvctl.kernels.rk4_run */
        if (m < 1) m = 1;
        double hs = (t1 - t0) / m;
        for (long i = 0; i < m; i++) {
            double t = t0 + i * hs;
            rk4_step(t, x, hs, piece, xs);
            memcpy(x, xs, sizeof xs);
            (*n_steps)++;
            for (int j = 0; j < N_STATE; j++) {
                if (!isfinite(x[j])) {
                    *fail_t = t + hs;
                    return 1;
                }
            }
        }
    }
    return 0;
}

/* ------------------------------------------------------------------------------------------ */
/* Input */

static void die(const char *what)
{
    fprintf(stderr, "case2_rk4: bad input: %s\n", what);
    exit(2);
}

static void expect(FILE *f, const char *key)
{
    char buf[128];
    if (fscanf(f, "%127s", buf) != 1 || strcmp(buf, key) != 0) die(key);
}

static int read_int(FILE *f, const char *what)
{
    int v;
    if (fscanf(f, "%d", &v) != 1) die(what);
    return v;
}

static void read_doubles(FILE *f, double *out, int n, const char *what)
{
    for (int i = 0; i < n; i++)
        if (fscanf(f, "%lf", &out[i]) != 1) die(what);
}

static void read_array(FILE *f, const char *key, double *out, int n)
{
    expect(f, key);
    if (read_int(f, key) != n) die(key);
    read_doubles(f, out, n, key);
}

static void read_problem(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        perror(path);
        exit(2);
    }
    expect(f, "auvctl_case2_rk4_input");
    if (read_int(f, "version") != 1) die("version");
    expect(f, "n_plant");
    if (read_int(f, "n_plant") != N_PLANT) die("n_plant");
    expect(f, "n_ctrl");
    if (read_int(f, "n_ctrl") != N_CTRL) die("n_ctrl");
    read_array(f, "x0", P.x0, N_STATE);

    expect(f, "trajectory");
    P.n_traj = read_int(f, "trajectory rows");
    if (P.n_traj < 1 || P.n_traj > MAX_ROWS || read_int(f, "trajectory columns") != 8) die("trajectory");
    for (int i = 0; i < P.n_traj; i++) read_doubles(f, P.traj[i], 8, "trajectory");

    expect(f, "disturbances");
    P.n_dist = read_int(f, "disturbance rows");
    if (P.n_dist < 0 || P.n_dist > MAX_ROWS || read_int(f, "disturbance columns") != 5) die("disturbances");
    for (int i = 0; i < P.n_dist; i++) read_doubles(f, P.dist[i], 5, "disturbances");

    read_array(f, "vp_plant", P.vp_plant, 9);
    read_array(f, "vp_model", P.vp_model, 9);
    read_array(f, "ap", P.ap, 4);
    read_array(f, "gp", P.gp, 3);
    expect(f, "kp");
    P.n_kp = read_int(f, "kp");
    if (P.n_kp < 1 || P.n_kp > MAX_ROWS) die("kp");
    read_doubles(f, P.kp, P.n_kp, "kp");

    expect(f, "kp_index");
    if (read_int(f, "kp_index") != N_KPIDX) die("kp_index count");
    for (int i = 0; i < N_KPIDX; i++) P.kpidx[i] = -1;
    for (int i = 0; i < N_KPIDX; i++) {
        char name[64];
        int idx, j;
        if (fscanf(f, "%63s %d", name, &idx) != 2) die("kp_index");
        for (j = 0; j < N_KPIDX; j++)
            if (strcmp(name, KP_NAMES[j]) == 0) break;
        if (j == N_KPIDX || idx < 0 || idx >= P.n_kp) die(name);
        P.kpidx[j] = idx;
    }
    for (int i = 0; i < N_KPIDX; i++)
        if (P.kpidx[i] < 0) die(KP_NAMES[i]);

    expect(f, "h");
    read_doubles(f, &P.h, 1, "h");
    expect(f, "segments");
    P.n_seg = read_int(f, "segments");
    if (P.n_seg < 1 || P.n_seg > MAX_SEGS) die("segments");
    for (int s = 0; s < P.n_seg; s++) {
        read_doubles(f, &P.seg_t0[s], 1, "segment t0");
        read_doubles(f, &P.seg_t1[s], 1, "segment t1");
        P.seg_piece[s] = read_int(f, "segment piece");
        if (P.seg_piece[s] < 0 || P.seg_piece[s] >= P.n_traj) die("segment piece");
    }
    expect(f, "end");
    fclose(f);
}

static int probe(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        perror(path);
        return 2;
    }
    expect(f, "probes");
    int n = read_int(f, "probes");
    for (int p = 0; p < n; p++) {
        double t, X[N_STATE], dX[N_STATE];
        read_doubles(f, &t, 1, "probe t");
        int k = read_int(f, "probe piece");
        if (k < 0 || k >= P.n_traj) die("probe piece");
        read_doubles(f, X, N_STATE, "probe X");
        closed_loop_rhs(t, X, k, dX);
        for (int i = 0; i < N_STATE; i++) printf("%.17g%c", dX[i], i + 1 < N_STATE ? ' ' : '\n');
    }
    fclose(f);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc != 2 && !(argc == 4 && strcmp(argv[2], "probe") == 0)) {
        fprintf(stderr, "usage: %s INPUT [probe PROBES]\n", argv[0]);
        return 2;
    }
    read_problem(argv[1]);
    if (argc == 4) return probe(argv[3]);

    double x[N_STATE], fail_t = 0.0;
    long n_steps = 0;
    struct timespec a, b;
    memcpy(x, P.x0, sizeof x);
    clock_gettime(CLOCK_MONOTONIC, &a);
    int failed = rk4_run(x, &n_steps, &fail_t);
    clock_gettime(CLOCK_MONOTONIC, &b);
    double elapsed = (double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec);
    for (int i = 0; i < N_STATE; i++) printf("%.17g\n", x[i]);
    printf("n_rhs %ld\nn_steps %ld\nintegration_s %.9f\n", n_rhs, n_steps, elapsed);
    if (failed) {
        printf("failed nonfinite %.17g\n", fail_t);
        return 1;
    }
    return 0;
}
