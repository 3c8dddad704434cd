/* mascot_vern.h (second part): Verner's 6(5) pair with adaptive steps and its 6th-order interpolant, for
 * mascot_sim.c (included there after mascot_dopri.h, whose initial-step rule it shares).
 *
 * The tableau (first part, rendered from mascot.simulate.compiled.verner_tableau): J. H. Verner's "most
 * efficient" 6(5) pair (Numer. Algorithms 53, 2010), 9 stages of which the 9th is f at the 6th-order
 * solution and the next step's first (FSAL): 8 evaluations per step. The error control is that of
 * mascot_dopri.h with the exponent of a 5th-order estimate: error = h sum_s e_s k_s, RMS norm of
 * error / (atol + rtol max(|w|, |w_new|)), accept when < 1, new step h * min(10, 0.9 err^(-1/6)) (after a
 * rejection at most h; on rejection h * max(0.2, 0.9 err^(-1/6))), the initial step of scipy's
 * select_initial_step for that order. A step that holds a sample adds Verner's three interpolation stages
 * (10-12) and samples w + h sum_s b_s(theta) k_s, of order 6 in theta. Every vector operation is in stage
 * order, per component, on one thread (the right-hand sides use -t THREADS as mascot_sim_rhs does): the
 * same bits for any number of threads.
 */
#ifndef MASCOT_SIM_LIBRARY
typedef struct {
  casadi_real k[12][NW], y[NW], ynew[NW], q[6][NW];
} mascot_vn_work;

/* stage s's argument (0-based s >= 1) w + h sum_{l < s} a_{s l} k_l, into out */
static void mascot_vn_argument(int s, const casadi_real* w, double h, const mascot_vn_work* d, casadi_real* out) {
  int j, l;
  for (j = 0; j < NW; ++j) {
    double acc = 0;
    for (l = 0; l < s; ++l) acc += mascot_vn_a[s - 1][l] * d->k[l][j];
    out[j] = w[j] + h * acc;
  }
}

/* one accepted step from (t, w, f = k[0]) of size at most *h; sets *done to the step done, ynew and k[8] */
static int mascot_vn_step(double t, double t_end, const casadi_real* w, double rtol, double atol, double* h,
                          double* done, mascot_sim_work* k, mascot_vn_work* d, long* evals) {
  int rejected = 0, s, l, j;
  for (;;) {
    double hh = *h, err = 0, fac;
    if (t + hh > t_end) hh = t_end - t;
    if (hh < 10 * (nextafter(t, INFINITY) - t)) return 1; /* step too small */
    for (s = 1; s < 9; ++s) { /* stages 2-9; the 9th's argument is the 6th-order solution */
      mascot_vn_argument(s, w, hh, d, d->ynew);
      if (mascot_sim_rhs(s >= 7 ? t + hh : t + mascot_vn_c[s] * hh, d->ynew, d->k[s], k)) return 1;
      ++*evals;
    }
    for (j = 0; j < NW; ++j) {
      double e = 0, sc = atol + rtol * (fabs(w[j]) > fabs(d->ynew[j]) ? fabs(w[j]) : fabs(d->ynew[j]));
      for (l = 0; l < 9; ++l) e += mascot_vn_e[l] * d->k[l][j];
      e = hh * e / sc;
      err += e * e;
    }
    err = sqrt(err / NW);
    if (err < 1) {
      fac = err == 0 ? 10 : 0.9 * pow(err, -1.0 / 6);
      if (fac > 10) fac = 10;
      if (rejected && fac > 1) fac = 1;
      *h = hh * fac;
      *done = hh;
      return 0;
    }
    fac = 0.9 * pow(err, -1.0 / 6);
    *h = hh * (fac > 0.2 ? fac : 0.2);
    rejected = 1;
  }
}

/* the interpolation stages 10-12 of the step (t, w, h) just taken and the coefficients q[p] = sum_s r_sp k_s */
static int mascot_vn_coefficients(double t, const casadi_real* w, double h, mascot_sim_work* k, mascot_vn_work* d,
                                  long* evals) {
  int s, j, p;
  for (s = 9; s < 12; ++s) {
    mascot_vn_argument(s, w, h, d, d->y);
    if (mascot_sim_rhs(t + mascot_vn_c[s] * h, d->y, d->k[s], k)) return 1;
    ++*evals;
  }
  for (p = 0; p < 6; ++p)
    for (j = 0; j < NW; ++j) {
      double q = 0;
      for (s = 0; s < 12; ++s) q += mascot_vn_r[s][p] * d->k[s][j];
      d->q[p][j] = q;
    }
  return 0;
}

/* w(t + theta h) = w + h theta (q0 + theta (q1 + ... + theta q5)), into out */
static void mascot_vn_dense(const casadi_real* w, double h, double theta, const mascot_vn_work* d, casadi_real* out) {
  int j, p;
  for (j = 0; j < NW; ++j) {
    double acc = d->q[5][j];
    for (p = 4; p >= 0; --p) acc = d->q[p][j] + theta * acc;
    out[j] = w[j] + h * theta * acc;
  }
}

/* mascot_vn_dense of a step (from w, of size h) for mascot_sim_step_samples */
typedef struct {
  const casadi_real* w;
  double h;
  const mascot_vn_work* d;
} mascot_vn_at;

static void mascot_vn_dense_at(const void* at, double theta, casadi_real* out) {
  const mascot_vn_at* a = (const mascot_vn_at*)at;
  mascot_vn_dense(a->w, a->h, theta, a->d, out);
}

/* the whole run: samples s = 1..samples at s * dt; returns the status of mascot_sim.c; the evaluations in
 * mascot_dp_evals (what the simulator prints for its explicit adaptive methods) */
static int mascot_vn_run(FILE* f, mascot_sim_header* hd, casadi_real* w, double dt, long samples, double rtol,
                         double atol, double limit, long progress, mascot_sim_work* k) {
  static mascot_vn_work d;
  double t = 0, h, done, t_end = (double)samples * dt;
  long s = 1, evals = 0, j;
  if (mascot_sim_rhs(0, w, d.k[0], k) ||
      mascot_dp_select_step(0, w, d.k[0], rtol, atol, 6, &h, k, d.ynew, d.y, d.k[1]))
    return 3;
  evals = 2;
  hd->step = h;
  while (s <= samples) {
    if (mascot_vn_step(t, t_end, w, rtol, atol, &h, &done, k, &d, &evals)) { mascot_dp_evals = evals; return 3; }
    hd->steps++;
    if (s <= samples && (double)s * dt < t + done && mascot_vn_coefficients(t, w, done, k, &d, &evals)) {
      mascot_dp_evals = evals;
      return 3;
    }
    {
      const mascot_vn_at at = {w, done, &d};
      const int status = mascot_sim_step_samples(f, hd, &s, samples, dt, t, done, d.ynew, mascot_vn_dense_at, &at,
                                                 limit, progress, k);
      if (status) { mascot_dp_evals = evals; return status; }
    }
    for (j = 0; j < NW; ++j) { w[j] = d.ynew[j]; d.k[0][j] = d.k[8][j]; }
    t += done;
    mascot_dp_evals = evals;
    if (mascot_sim_stop) return 2;
  }
  mascot_dp_evals = evals;
  return 0;
}
#endif /* MASCOT_SIM_LIBRARY */
