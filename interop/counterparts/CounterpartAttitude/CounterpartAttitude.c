/* CounterpartAttitude: the quaternion backstepping attitude controller with integral action of
 * Madeiras et al., "Saturated Trajectory Tracking Controller in the Body-Frame for Quadrotors",
 * Drones 2024, 8(4), 163, Section 3.3, written in C from the equations, with the corrections
 * of docs/ERRATA.md, as a native FMI 2.0 co-simulation FMU with Simulink-style bus-flattened
 * names (a bus `attitude_cmd` with a vector `tau` gives `attitude_cmd.tau[1]` ...).
 *
 * Frames are the paper's: world NED, body FRD. Quaternions are scalar first, q = (q0, qv), with
 * the Hamilton product a (x) b = (a0 b0 - av.bv, a0 bv + b0 av + av x bv), and R(q) maps body to
 * world. Per sample, with the inputs at t:
 *
 *   e_q = q_d^-1 (x) q = (q4e, q_ve)                               (57), corrected
 *   R~ = R(e_q)^T,   e_w = w - R~ w_d                               (58)
 *   sigma = sgn(q4e(t0)), sgn(0) = 1, latched at the first enabled sample (65)
 *   theta = R(q)^T (g e3 - a_d),   theta' = -w x theta - R(q)^T j_d  (29)
 *   q_ve' = 1/2 (q4e I + [q_ve x]) e_w,   q4e' = -1/2 q_ve . e_w    (59)
 *   c = 2 k1 theta x (q_ve x K - q4e K),  K = K_delta, and c' by the product rule
 *   x3 = sigma e_w + c + K_q q_ve + K_i q_i                          (70)
 *   tau_n = sigma (-c' - (1 + K_i) q_ve - K_q q_ve' - K_w x3)        (73) from d/dt (71)
 *   tau = w x J w + J (tau_n - e_w x (R~ w_d) + R~ w_d_dot)          (61)
 *
 * and after the sample q_i += h q_ve (64). Without the integral (use_integral = false) the
 * K_i terms drop out of x3 and tau_n. Disabled (enable = false): tau = 0, the integrator holds,
 * and sigma is not latched. The gains K_w, K_q, K_i are diagonal, given per axis (the defaults
 * are Table 1's LQR gains converted by (80)).
 *
 * The torque is computed on demand from the inputs at t (direct feedthrough) and held over the
 * step; the step commits the sample (sigma, q_i).
 */
#define MODEL_IDENTIFIER "CounterpartAttitude"
#define MODEL_GUID "{9e3a47c2-61b8-4f0d-8c15-3d7f2b9a5e60}"
#define FEEDTHROUGH 1

enum {
    /* parameters */
    V_J11, V_J12, V_J13, V_J21, V_J22, V_J23, V_J31, V_J32, V_J33, V_G, V_K1,
    V_KW_1, V_KW_2, V_KW_3, V_KQ_1, V_KQ_2, V_KQ_3, V_KI_1, V_KI_2, V_KI_3,
    /* inputs */
    V_Q_1, V_Q_2, V_Q_3, V_Q_4, V_W_1, V_W_2, V_W_3,
    V_QD_1, V_QD_2, V_QD_3, V_QD_4, V_WD_1, V_WD_2, V_WD_3, V_WDD_1, V_WDD_2, V_WDD_3,
    V_KD_1, V_KD_2, V_KD_3, V_KDD_1, V_KDD_2, V_KDD_3, V_AD_1, V_AD_2, V_AD_3, V_JD_1, V_JD_2, V_JD_3,
    /* outputs */
    V_TAU_1, V_TAU_2, V_TAU_3, V_EQ_1, V_EQ_2, V_EQ_3, V_EQ_4, V_EW_1, V_EW_2, V_EW_3,
    V_QI_1, V_QI_2, V_QI_3, V_SIGMA,
    N_REAL
};
enum { B_USE_INTEGRAL, B_ENABLE, N_BOOLEAN };

typedef struct {
    double q_i[3];        /* the integrator (64) */
    double sigma;         /* 0 until latched */
    double q_ve[3];       /* the sample computed last: what the step integrates */
    double sigma_next;    /* the sign that sample used (0: disabled) */
} ModelState;

#include "fmi2_cosim.h"

static const double REAL_START[N_REAL] = {
    2.2e-3, 0.0, 0.0, 0.0, 2.9e-3, 0.0, 0.0, 0.0, 5.3e-3, 9.81, 0.02,
    1.0922322797039685, 1.0922322797039685, 1.0933546287438791,
    234.08189627310924, 234.08189627310924, 82.4755995399255,
    91.55561674766044, 91.55561674766044, 32.33657052327662,
    1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
};
static const int REAL_KIND[N_REAL] = {
    K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER,
    K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER,
    K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER,
    K_INPUT, K_INPUT, K_INPUT, K_INPUT, K_INPUT, K_INPUT, K_INPUT, K_INPUT, K_INPUT, K_INPUT, K_INPUT, K_INPUT,
    K_INPUT, K_INPUT, K_INPUT, K_INPUT, K_INPUT, K_INPUT, K_INPUT, K_INPUT, K_INPUT, K_INPUT, K_INPUT, K_INPUT,
    K_INPUT, K_INPUT, K_INPUT, K_INPUT, K_INPUT,
    K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT,
    K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT,
};
static const int BOOLEAN_START[NB_] = {1, 1};
static const int BOOLEAN_KIND[NB_] = {K_PARAMETER, K_INPUT};

typedef struct { double x, y, z; } vec;

static vec v3(const double *a) { vec r = {a[0], a[1], a[2]}; return r; }
static vec add(vec a, vec b) { vec r = {a.x + b.x, a.y + b.y, a.z + b.z}; return r; }
static vec sub(vec a, vec b) { vec r = {a.x - b.x, a.y - b.y, a.z - b.z}; return r; }
static vec mul(double k, vec a) { vec r = {k * a.x, k * a.y, k * a.z}; return r; }
static vec had(const double *k, vec a) { vec r = {k[0] * a.x, k[1] * a.y, k[2] * a.z}; return r; }
static double dot(vec a, vec b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static vec crs(vec a, vec b) {
    vec r = {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
    return r;
}
/* M a and M^T a for a row-major 3x3 matrix */
static vec mv(const double *M, vec a) {
    vec r = {M[0] * a.x + M[1] * a.y + M[2] * a.z, M[3] * a.x + M[4] * a.y + M[5] * a.z,
             M[6] * a.x + M[7] * a.y + M[8] * a.z};
    return r;
}
static vec mtv(const double *M, vec a) {
    vec r = {M[0] * a.x + M[3] * a.y + M[6] * a.z, M[1] * a.x + M[4] * a.y + M[7] * a.z,
             M[2] * a.x + M[5] * a.y + M[8] * a.z};
    return r;
}
/* R(q), body to world, scalar-first q (not assumed unit: the formula of a unit quaternion) */
static void rot(double a, vec v, double *R) {
    double b = v.x, c = v.y, d = v.z;
    R[0] = a * a + b * b - c * c - d * d; R[1] = 2 * (b * c - a * d);         R[2] = 2 * (b * d + a * c);
    R[3] = 2 * (b * c + a * d);         R[4] = a * a - b * b + c * c - d * d; R[5] = 2 * (c * d - a * b);
    R[6] = 2 * (b * d - a * c);         R[7] = 2 * (c * d + a * b);         R[8] = a * a - b * b - c * c + d * d;
}

static void put(double *r, int at, vec a) { r[at] = a.x; r[at + 1] = a.y; r[at + 2] = a.z; }

static int model_initialize(Data *d, char *msg, size_t n) {
    const double *r = d->r, *J = r + V_J11;
    double det;
    int i;
    static const char *names[] = {"K_w[1]", "K_w[2]", "K_w[3]", "K_q[1]", "K_q[2]", "K_q[3]", "K_i[1]", "K_i[2]", "K_i[3]"};
    for (i = 0; i < V_Q_1; i++)
        if (!isfinite(r[i])) { snprintf(msg, n, "invalid parameter (value reference %d): not finite", i); return 1; }
    if (!(r[V_G] > 0)) { snprintf(msg, n, "invalid parameter 'g': must be > 0, got %g", r[V_G]); return 1; }
    if (!(r[V_K1] >= 0)) { snprintf(msg, n, "invalid parameter 'k1': must be >= 0, got %g", r[V_K1]); return 1; }
    for (i = 0; i < 9; i++)
        if (!(r[V_KW_1 + i] > 0)) { snprintf(msg, n, "invalid parameter '%s': must be > 0, got %g", names[i], r[V_KW_1 + i]); return 1; }
    det = J[0] * (J[4] * J[8] - J[5] * J[7]) - J[1] * (J[3] * J[8] - J[5] * J[6]) + J[2] * (J[3] * J[7] - J[4] * J[6]);
    if (fabs(J[1] - J[3]) > 1e-12 * fabs(J[0]) || fabs(J[2] - J[6]) > 1e-12 * fabs(J[0]) ||
        fabs(J[5] - J[7]) > 1e-12 * fabs(J[0]) || !(J[0] > 0) || !(J[0] * J[4] - J[1] * J[3] > 0) || !(det > 0)) {
        snprintf(msg, n, "invalid parameter 'J': must be symmetric positive definite (det %g)", det);
        return 1;
    }
    memset(&d->s, 0, sizeof d->s);
    return 0;
}

static int model_outputs(Data *d, char *msg, size_t n) {
    double *r = d->r;
    const double *kw = r + V_KW_1, *kq = r + V_KQ_1, *ki = r + V_KI_1, *J = r + V_J11;
    double q0 = r[V_Q_1], qd0 = r[V_QD_1], q4e, sigma, Rt[9], R[9], q4e_d, k1 = r[V_K1];
    vec qv = v3(r + V_Q_2), w = v3(r + V_W_1), qdv = v3(r + V_QD_2), wd = v3(r + V_WD_1), wdd = v3(r + V_WDD_1);
    vec K = v3(r + V_KD_1), Kd = v3(r + V_KDD_1), ad = v3(r + V_AD_1), jd = v3(r + V_JD_1);
    vec qve, Rwd, ew, qve_d, c = {0, 0, 0}, c_d = {0, 0, 0}, x3, tau_n, tau, qi = v3(d->s.q_i);
    int integral = d->b[B_USE_INTEGRAL];
    (void)msg; (void)n;
    /* e_q = conj(q_d) (x) q, scalar first: (qd0 q0 + qdv.qv, qd0 qv - q0 qdv - qdv x qv) */
    q4e = qd0 * q0 + dot(qdv, qv);
    qve = sub(sub(mul(qd0, qv), mul(q0, qdv)), crs(qdv, qv));
    rot(q4e, qve, Rt);                 /* R(e_q) = R~^T */
    Rwd = mtv(Rt, wd);                 /* R~ w_d */
    ew = sub(w, Rwd);
    r[V_EQ_1] = q4e;
    put(r, V_EQ_2, qve);
    put(r, V_EW_1, ew);
    put(r, V_QI_1, qi);
    if (!d->b[B_ENABLE]) {
        d->s.q_ve[0] = d->s.q_ve[1] = d->s.q_ve[2] = 0.0;
        d->s.sigma_next = 0.0;
        r[V_TAU_1] = r[V_TAU_2] = r[V_TAU_3] = 0.0;
        r[V_SIGMA] = d->s.sigma;
        return 0;
    }
    sigma = d->s.sigma != 0.0 ? d->s.sigma : (q4e >= 0.0 ? 1.0 : -1.0);
    /* (59) */
    qve_d = mul(0.5, add(mul(q4e, ew), crs(qve, ew)));
    q4e_d = -0.5 * dot(qve, ew);
    if (k1 != 0.0) {
        vec e3g = {-ad.x, -ad.y, r[V_G] - ad.z}, th, th_d, m, m_d;
        rot(q0, qv, R);
        th = mtv(R, e3g);                                        /* (29) */
        th_d = sub(mul(-1.0, crs(w, th)), mtv(R, jd));
        m = sub(crs(qve, K), mul(q4e, K));
        m_d = add(sub(crs(qve_d, K), mul(q4e_d, K)), sub(crs(qve, Kd), mul(q4e, Kd)));
        c = mul(2.0 * k1, crs(th, m));
        c_d = mul(2.0 * k1, add(crs(th_d, m), crs(th, m_d)));
    }
    x3 = add(add(mul(sigma, ew), c), had(kq, qve));              /* (70) */
    if (integral) x3 = add(x3, had(ki, qi));
    {
        vec lin = qve;                                           /* (I + K_i) q_ve, or q_ve */
        if (integral) lin = add(qve, had(ki, qve));
        tau_n = mul(sigma, sub(sub(sub(mul(-1.0, c_d), lin), had(kq, qve_d)), had(kw, x3)));
    }
    /* (61) */
    tau = add(crs(w, mv(J, w)), mv(J, add(sub(tau_n, crs(ew, Rwd)), mtv(Rt, wdd))));
    put(r, V_TAU_1, tau);
    r[V_SIGMA] = sigma;
    d->s.q_ve[0] = qve.x; d->s.q_ve[1] = qve.y; d->s.q_ve[2] = qve.z;
    d->s.sigma_next = sigma;
    return 0;
}

static int model_step(Data *d, double t, double h, char *msg, size_t n) {
    int i;
    (void)t; (void)msg; (void)n;
    if (d->s.sigma == 0.0) d->s.sigma = d->s.sigma_next;
    if (d->b[B_USE_INTEGRAL])
        for (i = 0; i < 3; i++) d->s.q_i[i] += h * d->s.q_ve[i];
    return 0;
}
