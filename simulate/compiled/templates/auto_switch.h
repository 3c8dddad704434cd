/* mascot_auto.h: method "auto", Dormand-Prince 5(4) while the problem is not stiff, Rodas5P while it is.
 *
 * Included after mascot_dopri.h and mascot_ros.h (it uses both steps and both dense outputs unchanged).
 * The two stiffness tests (docs/simulation.md, "--method auto"):
 *
 *  - on Dormand-Prince steps, Hairer's test of DOPRI5 (Hairer, Wanner, Solving ODE II, Sec. IV.2;
 *    the dopri5.f code): h rho with rho = |k7 - k6| / |y7 - y6|, the secant of f between the last two
 *    stages (both at t + h), estimates h |lambda| of the dominant eigenvalue; DOPRI5's stability region
 *    reaches about 3.3 on the negative axis, so h rho > 3.25 on MASCOT_AUTO_STIFF accepted steps
 *    (a run of non-stiff steps of MASCOT_AUTO_RESET resets the count) switches to Rodas5P;
 *  - on Rodas5P steps, an upper bound of the spectral radius, the Gershgorin bound of the Jacobian in
 *    the error weights: rho(J) <= max_i sum_j |J_ij| sc_j / sc_i (a similarity D J D^-1 with
 *    D = diag(1 / sc), sc_j = atol + rtol |w_j|). When h rho_bound <= 3.25 on MASCOT_AUTO_NONSTIFF
 *    accepted steps in a row, Dormand-Prince is stable at Rodas5P's step and cheaper per step: switch.
 *    An upper bound, so a switch back never trusts an underestimate of the stiffness.
 *
 * The run starts with Dormand-Prince. A switch keeps the state, f there (Dormand-Prince's last stage or the f1
 * of the Rodas5P step: no extra evaluation) and the step size, which the new method's error control then adapts.
 */
#ifndef MASCOT_SIM_LIBRARY
#define MASCOT_AUTO_STIFF 15
#define MASCOT_AUTO_RESET 6
#define MASCOT_AUTO_NONSTIFF 3
#define MASCOT_AUTO_LIMIT 3.25

typedef struct {
  long dp_steps, ros_steps, switches;
} mascot_auto_counts;
static mascot_auto_counts mascot_auto_last;

/* the Gershgorin bound of J (just evaluated in S) in the error weights of w */
static double mascot_auto_radius(const mascot_ros_sys* S, const casadi_real* w, double rtol, double atol) {
  double best = 0;
  int i, q;
  for (i = 0; i < S->n; ++i) {
    double row = 0, si = atol + rtol * fabs(w[i]);
    for (q = S->jp[i]; q < S->jp[i + 1]; ++q) row += fabs(S->jv[q]) * (atol + rtol * fabs(w[S->jj[q]]));
    row /= si;
    if (row > best) best = row;
  }
  return best;
}

/* the whole run: samples s = 1..samples at s * dt; returns the status of mascot_sim.c */
static int mascot_auto_run(FILE* f, mascot_sim_header* hd, casadi_real* w, double dt, long samples, double rtol,
                           double atol, double limit, long progress, const mascot_ros_coef* co, mascot_sim_work* k) {
  static mascot_dp_work dp;
  static mascot_ros_work rw;
  static casadi_real ysti[NW];
  static mascot_ros_sys S;
  mascot_ros_counts* n = &mascot_ros_last;
  mascot_auto_counts* a = &mascot_auto_last;
  double t = 0, h, done, t_end = (double)samples * dt;
  long s = 1, j, evals = 0;
  int status = 0, stiff = 0, count = 0, calm = 0;
  memset(a, 0, sizeof *a);
  memset(n, 0, sizeof *n);
  if (mascot_ros_start(&S)) return 3;
  if (mascot_sim_rhs(0, w, dp.k[0], k) || mascot_dp_initial(0, w, dp.k[0], rtol, atol, &h, k, &dp)) status = 3;
  evals = 2;
  if (!status) hd->step = h;
  while (!status && s <= samples) {
    const int ros = stiff; /* the method of this step; stiff becomes the next step's */
    if (!ros) {
      double num = 0, den = 0;
      if (mascot_dp_step(t, t_end, w, rtol, atol, &h, &done, k, &dp, &evals)) { status = 3; break; }
      for (j = 0; j < NW; ++j) { /* stage 6's argument y + h sum a_6l k_l (mascot_dp_step overwrote it) */
        double acc = 0;
        int l;
        for (l = 0; l < 5; ++l) acc += mascot_dp_a[5][l] * dp.k[l][j];
        ysti[j] = w[j] + done * acc;
        num += (dp.k[6][j] - dp.k[5][j]) * (dp.k[6][j] - dp.k[5][j]);
        den += (dp.ynew[j] - ysti[j]) * (dp.ynew[j] - ysti[j]);
      }
      a->dp_steps++;
      if (den > 0 && done * sqrt(num / den) > MASCOT_AUTO_LIMIT) {
        calm = 0;
        if (++count >= MASCOT_AUTO_STIFF) { stiff = 1; count = 0; a->switches++; }
      } else if (++calm >= MASCOT_AUTO_RESET) {
        count = 0;
      }
      if (s <= samples && (double)s * dt < t + done) mascot_dp_coefficients(&dp);
    } else {
      if (mascot_ros_step(t, t_end, w, rtol, atol, co, &h, &done, &S, k, &rw, n) ||
          mascot_sim_rhs(t + done, rw.ynew, rw.f1, k)) { status = 3; break; }
      n->evals++;
      a->ros_steps++;
      if (done * mascot_auto_radius(&S, w, rtol, atol) <= MASCOT_AUTO_LIMIT) { /* J is the one at (t, w) */
        if (++count >= MASCOT_AUTO_NONSTIFF) { stiff = 0; count = 0; calm = 0; a->switches++; }
      } else {
        count = 0;
      }
      if (s <= samples && (double)s * dt < t + done) mascot_ros_coefficients(co, &rw);
    }
    hd->steps++;
    {
      const mascot_ros_at at_ros = {w, co, &rw};
      const mascot_dp_at at_dp = {w, done, &dp};
      status = ros ? mascot_sim_step_samples(f, hd, &s, samples, dt, t, done, rw.ynew, mascot_ros_dense_at, &at_ros,
                                             limit, progress, k)
                   : mascot_sim_step_samples(f, hd, &s, samples, dt, t, done, dp.ynew, mascot_dp_dense_at, &at_dp,
                                             limit, progress, k);
    }
    if (status) break;
    /* the new state and f there (Dormand-Prince's last stage, or the f1 Rodas5P evaluated) for either method */
    memcpy(w, ros ? rw.ynew : dp.ynew, NW * sizeof(casadi_real));
    memcpy(rw.f0, ros ? rw.f1 : dp.k[6], NW * sizeof(casadi_real));
    memcpy(dp.k[0], rw.f0, NW * sizeof(casadi_real));
    t += done;
    if (mascot_sim_stop) status = 2;
  }
  mascot_dp_evals = evals;
  n->evals += evals;
  mascot_ros_free(&S);
  return status;
}
#endif /* MASCOT_SIM_LIBRARY */
