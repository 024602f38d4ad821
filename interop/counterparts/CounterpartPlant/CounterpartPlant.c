/* CounterpartPlant: a quadrotor rigid body written to the conventions of a typical Modelica or
 * Simulink export, as a native FMI 2.0 co-simulation FMU. It is not quadfmu's plant: it stands
 * for a user's vehicle model in quadfmu's plant slot.
 *
 * Conventions: world frame ENU (x east, y north, z up, gravity -g z); body frame FLU (x forward,
 * y left, z up); the attitude quaternion q = (q0, q1, q2, q3) is scalar first and maps body to
 * world; the velocity v is the world-frame velocity; the outputs phi, theta, psi are the Z-Y-X
 * Euler angles of R(q) in these frames; the inputs are the four rotor speeds (rad/s).
 *
 * Rotors (an X quadrotor, arm l): rotor 1 front-left, 2 front-right, 3 rear-right, 4 rear-left;
 * 1 and 3 turn clockwise seen from above, 2 and 4 anticlockwise. Rotor i gives the thrust
 * f_i = k_f omega_i^2 along body +z and reacts on the body with the drag torque k_m omega_i^2,
 * against its own spin: +z (up) for a clockwise rotor, -z for an anticlockwise one.
 *
 *   r' = v,   v' = R(q) (0, 0, sum f_i) / m - (0, 0, g),   q' = 1/2 q (x) (0, w),
 *   w' = J^-1 (tau - w x J w),   tau = sum_i p_i x (0, 0, f_i) + (0, 0, sum_i s_i k_m omega_i^2)
 *
 * Integrator: the embedded Runge-Kutta pair of Dormand and Prince, order 5(4), with step-size
 * control on the mixed tolerance atol + rtol |y| per state, stepping exactly to each
 * communication point; the rotor speeds are held over the communication step. The quaternion
 * is renormalised after every accepted internal step.
 *
 * Ground (ground = true): the half-space z < 0 is rigid ground. A vehicle that rests on it stays
 * at rest (v = w = 0, z = 0) while its thrust does not lift it, (R e3)_z sum f_i / m <= g at the
 * start of a communication step; a vehicle found at z <= 0 at the end of one touches down
 * inelastically (z = 0, v = w = 0) and rests.
 */
#define MODEL_IDENTIFIER "CounterpartPlant"
#define MODEL_GUID "{5b0c1d64-3f5e-4d2a-9a61-0c28a1e7c0a1}"
#define FEEDTHROUGH 0

enum {
    /* parameters */
    V_M, V_J11, V_J12, V_J13, V_J21, V_J22, V_J23, V_J31, V_J32, V_J33, V_G, V_KF, V_KM, V_L,
    V_R0_1, V_R0_2, V_R0_3, V_Q0_1, V_Q0_2, V_Q0_3, V_Q0_4, V_RTOL, V_ATOL,
    /* inputs */
    V_OMEGA_1, V_OMEGA_2, V_OMEGA_3, V_OMEGA_4,
    /* outputs */
    V_R_1, V_R_2, V_R_3, V_V_1, V_V_2, V_V_3, V_Q_1, V_Q_2, V_Q_3, V_Q_4, V_W_1, V_W_2, V_W_3,
    V_PHI, V_THETA, V_PSI,
    N_REAL
};
enum { B_GROUND, N_BOOLEAN };

typedef struct {
    double y[13];          /* r (3), v (3), q (4, scalar first), w (3) */
    double Jinv[9];
    double h_int;          /* the last accepted internal step, the first guess of the next */
    double steps;          /* accepted internal steps so far */
    int landed;
} ModelState;

#include "fmi2_cosim.h"

static const double REAL_START[N_REAL] = {
    0.55, 2.2e-3, 0.0, 0.0, 0.0, 2.9e-3, 0.0, 0.0, 0.0, 5.3e-3, 9.81, 1.0e-5, 1.3e-7, 0.18,
    0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1e-10, 1e-12,
    0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
};
static const int REAL_KIND[N_REAL] = {
    K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER,
    K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER,
    K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER, K_PARAMETER,
    K_PARAMETER, K_PARAMETER,
    K_INPUT, K_INPUT, K_INPUT, K_INPUT,
    K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT,
    K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT, K_OUTPUT,
};
static const int BOOLEAN_START[NB_] = {1};
static const int BOOLEAN_KIND[NB_] = {K_PARAMETER};

/* R(q), body to world, for a scalar-first unit quaternion; row-major */
static void rot(const double *q, double *R) {
    double a = q[0], b = q[1], c = q[2], d = q[3];
    R[0] = a * a + b * b - c * c - d * d; R[1] = 2 * (b * c - a * d);         R[2] = 2 * (b * d + a * c);
    R[3] = 2 * (b * c + a * d);         R[4] = a * a - b * b + c * c - d * d; R[5] = 2 * (c * d - a * b);
    R[6] = 2 * (b * d - a * c);         R[7] = 2 * (c * d + a * b);         R[8] = a * a - b * b - c * c + d * d;
}

/* the thrust and body torques of the four rotor speeds */
static void rotor_forces(const Data *d, double *T, double *tau) {
    const double *r = d->r;
    double s = r[V_L] / sqrt(2.0);
    /* rotor positions (x, y) in FLU and spins (+1: clockwise seen from above) */
    const double px[4] = {s, s, -s, -s}, py[4] = {s, -s, -s, s}, spin[4] = {1.0, -1.0, 1.0, -1.0};
    int i;
    *T = 0.0;
    tau[0] = tau[1] = tau[2] = 0.0;
    for (i = 0; i < 4; i++) {
        double om = r[V_OMEGA_1 + i];
        double f = r[V_KF] * om * om;
        *T += f;
        tau[0] += py[i] * f;          /* (x, y, 0) x (0, 0, f) = (y f, -x f, 0) */
        tau[1] -= px[i] * f;
        tau[2] += spin[i] * r[V_KM] * om * om;
    }
}

static void rates(const Data *d, double T, const double *tau, const double *y, double *dy) {
    const double *r = d->r, *Ji = d->s.Jinv;
    const double *q = y + 6, *w = y + 10;
    double R[9], Jw[3], c[3];
    double m = r[V_M];
    rot(q, R);
    dy[0] = y[3]; dy[1] = y[4]; dy[2] = y[5];
    dy[3] = R[2] * T / m;
    dy[4] = R[5] * T / m;
    dy[5] = R[8] * T / m - r[V_G];
    /* q' = 1/2 q (x) (0, w) */
    dy[6] = 0.5 * (-q[1] * w[0] - q[2] * w[1] - q[3] * w[2]);
    dy[7] = 0.5 * (q[0] * w[0] + q[2] * w[2] - q[3] * w[1]);
    dy[8] = 0.5 * (q[0] * w[1] + q[3] * w[0] - q[1] * w[2]);
    dy[9] = 0.5 * (q[0] * w[2] + q[1] * w[1] - q[2] * w[0]);
    Jw[0] = r[V_J11] * w[0] + r[V_J12] * w[1] + r[V_J13] * w[2];
    Jw[1] = r[V_J21] * w[0] + r[V_J22] * w[1] + r[V_J23] * w[2];
    Jw[2] = r[V_J31] * w[0] + r[V_J32] * w[1] + r[V_J33] * w[2];
    c[0] = tau[0] - (w[1] * Jw[2] - w[2] * Jw[1]);
    c[1] = tau[1] - (w[2] * Jw[0] - w[0] * Jw[2]);
    c[2] = tau[2] - (w[0] * Jw[1] - w[1] * Jw[0]);
    dy[10] = Ji[0] * c[0] + Ji[1] * c[1] + Ji[2] * c[2];
    dy[11] = Ji[3] * c[0] + Ji[4] * c[1] + Ji[5] * c[2];
    dy[12] = Ji[6] * c[0] + Ji[7] * c[1] + Ji[8] * c[2];
}

static void publish(Data *d) {
    double *r = d->r, *y = d->s.y, R[9];
    int i;
    for (i = 0; i < 3; i++) {
        r[V_R_1 + i] = y[i];
        r[V_V_1 + i] = y[3 + i];
        r[V_W_1 + i] = y[10 + i];
    }
    for (i = 0; i < 4; i++) r[V_Q_1 + i] = y[6 + i];
    rot(y + 6, R);
    r[V_PHI] = atan2(R[7], R[8]);
    r[V_THETA] = asin(R[6] > 1.0 ? -1.0 : (R[6] < -1.0 ? 1.0 : -R[6]));
    r[V_PSI] = atan2(R[3], R[0]);
}

static int bad(char *msg, size_t n, const char *name, const char *what, double x) {
    snprintf(msg, n, "invalid parameter '%s': %s, got %g", name, what, x);
    return 1;
}

static int model_initialize(Data *d, char *msg, size_t n) {
    double *r = d->r, *J = r + V_J11, *Ji = d->s.Jinv, det, nq;
    static const char *jn[9] = {"J[1,1]", "J[1,2]", "J[1,3]", "J[2,1]", "J[2,2]", "J[2,3]", "J[3,1]", "J[3,2]", "J[3,3]"};
    int i;
    for (i = 0; i < V_OMEGA_1; i++)
        if (!isfinite(r[i])) return bad(msg, n, i >= V_J11 && i <= V_J33 ? jn[i - V_J11] : "parameter", "must be finite", r[i]);
    if (!(r[V_M] > 0)) return bad(msg, n, "m", "must be > 0", r[V_M]);
    if (!(r[V_G] > 0)) return bad(msg, n, "g", "must be > 0", r[V_G]);
    if (!(r[V_KF] > 0)) return bad(msg, n, "k_f", "must be > 0", r[V_KF]);
    if (!(r[V_KM] > 0)) return bad(msg, n, "k_m", "must be > 0", r[V_KM]);
    if (!(r[V_L] > 0)) return bad(msg, n, "l", "must be > 0", r[V_L]);
    if (!(r[V_RTOL] > 0)) return bad(msg, n, "rtol", "must be > 0", r[V_RTOL]);
    if (!(r[V_ATOL] > 0)) return bad(msg, n, "atol", "must be > 0", r[V_ATOL]);
    if (fabs(J[1] - J[3]) > 1e-12 * fabs(J[0]) || fabs(J[2] - J[6]) > 1e-12 * fabs(J[0]) ||
        fabs(J[5] - J[7]) > 1e-12 * fabs(J[0]))
        return bad(msg, n, "J", "must be symmetric (J[1,2] = J[2,1], ...); J[1,2]", J[1]);
    /* positive definite: the leading principal minors are > 0 */
    det = J[0] * (J[4] * J[8] - J[5] * J[7]) - J[1] * (J[3] * J[8] - J[5] * J[6]) + J[2] * (J[3] * J[7] - J[4] * J[6]);
    if (!(J[0] > 0) || !(J[0] * J[4] - J[1] * J[3] > 0) || !(det > 0))
        return bad(msg, n, "J", "must be positive definite; det J", det);
    Ji[0] = (J[4] * J[8] - J[5] * J[7]) / det; Ji[1] = (J[2] * J[7] - J[1] * J[8]) / det; Ji[2] = (J[1] * J[5] - J[2] * J[4]) / det;
    Ji[3] = (J[5] * J[6] - J[3] * J[8]) / det; Ji[4] = (J[0] * J[8] - J[2] * J[6]) / det; Ji[5] = (J[2] * J[3] - J[0] * J[5]) / det;
    Ji[6] = (J[3] * J[7] - J[4] * J[6]) / det; Ji[7] = (J[1] * J[6] - J[0] * J[7]) / det; Ji[8] = (J[0] * J[4] - J[1] * J[3]) / det;
    if (d->b[B_GROUND] && r[V_R0_3] < 0)
        return bad(msg, n, "r_start[3]", "is below the ground (z up, ground = true)", r[V_R0_3]);
    nq = sqrt(r[V_Q0_1] * r[V_Q0_1] + r[V_Q0_2] * r[V_Q0_2] + r[V_Q0_3] * r[V_Q0_3] + r[V_Q0_4] * r[V_Q0_4]);
    if (!(nq > 0)) return bad(msg, n, "q_start", "must be a nonzero quaternion; its norm", nq);
    memset(d->s.y, 0, sizeof d->s.y);
    for (i = 0; i < 3; i++) d->s.y[i] = r[V_R0_1 + i];
    for (i = 0; i < 4; i++) d->s.y[6 + i] = r[V_Q0_1 + i] / nq;
    d->s.landed = d->b[B_GROUND] && r[V_R0_3] <= 0;
    d->s.h_int = 0.0;
    d->s.steps = 0.0;
    publish(d);
    return 0;
}

static int model_outputs(Data *d, char *msg, size_t n) {
    (void)d; (void)msg; (void)n;
    return 0;
}

/* Dormand-Prince 5(4) */
/* the nodes c_i are not needed: the rates do not depend on time (the inputs are held) */
static const double A21 = 1.0 / 5;
static const double A31 = 3.0 / 40, A32 = 9.0 / 40;
static const double A41 = 44.0 / 45, A42 = -56.0 / 15, A43 = 32.0 / 9;
static const double A51 = 19372.0 / 6561, A52 = -25360.0 / 2187, A53 = 64448.0 / 6561, A54 = -212.0 / 729;
static const double A61 = 9017.0 / 3168, A62 = -355.0 / 33, A63 = 46732.0 / 5247, A64 = 49.0 / 176,
                    A65 = -5103.0 / 18656;
static const double B1 = 35.0 / 384, B3 = 500.0 / 1113, B4 = 125.0 / 192, B5 = -2187.0 / 6784, B6 = 11.0 / 84;
static const double E1 = 71.0 / 57600, E3 = -71.0 / 16695, E4 = 71.0 / 1920, E5 = -17253.0 / 339200,
                    E6 = 22.0 / 525, E7 = -1.0 / 40;

static int integrate(Data *d, double H, char *msg, size_t n) {
    double T, tau[3];
    double *y = d->s.y, k1[13], k2[13], k3[13], k4[13], k5[13], k6[13], k7[13], yt[13], yn[13];
    double t = 0.0, rtol = d->r[V_RTOL], atol = d->r[V_ATOL];
    double h_try = d->s.h_int > 0 ? d->s.h_int : H / 4;
    int i, tries = 0;
    rotor_forces(d, &T, tau);
    rates(d, T, tau, y, k1);
    while (t < H) {
        double err = 0.0, fac, h = h_try;
        int last = t + h >= H * (1 - 1e-12);
        if (++tries > 200000) {
            snprintf(msg, n, "the integrator took more than 200000 internal steps in one communication step");
            return 1;
        }
        if (last) h = H - t;
        for (i = 0; i < 13; i++) yt[i] = y[i] + h * A21 * k1[i];
        rates(d, T, tau, yt, k2);
        for (i = 0; i < 13; i++) yt[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
        rates(d, T, tau, yt, k3);
        for (i = 0; i < 13; i++) yt[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        rates(d, T, tau, yt, k4);
        for (i = 0; i < 13; i++) yt[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        rates(d, T, tau, yt, k5);
        for (i = 0; i < 13; i++)
            yt[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        rates(d, T, tau, yt, k6);
        for (i = 0; i < 13; i++) yn[i] = y[i] + h * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i]);
        rates(d, T, tau, yn, k7);
        for (i = 0; i < 13; i++) {
            double e = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            double sc = atol + rtol * fmax(fabs(y[i]), fabs(yn[i]));
            err += (e / sc) * (e / sc);
        }
        err = sqrt(err / 13);
        if (!isfinite(err)) {
            snprintf(msg, n, "the state became non-finite");
            return 1;
        }
        fac = fmin(5.0, fmax(0.2, 0.9 * pow(fmax(err, 1e-300), -0.2)));
        if (err <= 1.0) {                          /* accepted */
            double nq = sqrt(yn[6] * yn[6] + yn[7] * yn[7] + yn[8] * yn[8] + yn[9] * yn[9]);
            for (i = 6; i < 10; i++) yn[i] /= nq;
            memcpy(y, yn, sizeof yn);
            rates(d, T, tau, y, k1);               /* the renormalised state's rates start the next step */
            d->s.steps += 1;
            t = last ? H : t + h;
            if (!last) h_try = h * fac;            /* a step cut short at H keeps the guess it had */
        } else {
            h_try = h * fac;
        }
    }
    d->s.h_int = h_try;
    return 0;
}

static int model_step(Data *d, double t, double H, char *msg, size_t n) {
    double T, tau[3], R[9];
    double *y = d->s.y;
    int i;
    (void)t;
    for (i = 0; i < 4; i++)
        if (!isfinite(d->r[V_OMEGA_1 + i])) {
            snprintf(msg, n, "rotor speed omega[%d] is %g", i + 1, d->r[V_OMEGA_1 + i]);
            return 1;
        }
    if (d->s.landed) {
        rotor_forces(d, &T, tau);
        rot(y + 6, R);
        if (R[8] * T / d->r[V_M] - d->r[V_G] <= 0.0) {       /* the ground holds it */
            for (i = 3; i < 6; i++) y[i] = 0.0;
            for (i = 10; i < 13; i++) y[i] = 0.0;
            y[2] = 0.0;
            publish(d);
            return 0;
        }
        d->s.landed = 0;                                       /* lift-off */
    }
    if (integrate(d, H, msg, n) != 0) return 1;
    if (d->b[B_GROUND] && y[2] <= 0.0) {                       /* touchdown */
        y[2] = 0.0;
        for (i = 3; i < 6; i++) y[i] = 0.0;
        for (i = 10; i < 13; i++) y[i] = 0.0;
        d->s.landed = 1;
    }
    publish(d);
    return 0;
}
