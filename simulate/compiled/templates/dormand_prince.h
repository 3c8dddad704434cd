/* mascot_dopri.h: Dormand-Prince 5(4) with adaptive steps, for mascot_sim.c (included there).
 *
 * The method, error control and dense output of scipy.integrate.RK45 (Dormand, Prince 1980;
 * Hairer, Norsett, Wanner, Solving ODE I, Sec. II.4 and II.6): steps with the 5th-order
 * formula, error = h sum_s E_s k_s, RMS norm of error / (atol + rtol max(|w|, |w_new|)),
 * accept when < 1, new step h * min(10, 0.9 err^(-1/5)) (after a rejection at most h;
 * on rejection h * max(0.2, 0.9 err^(-1/5))), the initial step of scipy's
 * select_initial_step, and the 4th-order continuous extension (Shampine 1986) for the
 * output samples. Not the closed-loop RK4 of the CasADi backend: an extra method.
 * With MASCOT_SIM_LIBRARY (the closed-loop FMU) only the step, its initial step and the dense
 * output are compiled; mascot_dp_run (the simulator's whole run with file output) is left out.
 */
static const double mascot_dp_c[7] = {0, 1.0 / 5, 3.0 / 10, 4.0 / 5, 8.0 / 9, 1, 1};
static const double mascot_dp_a[7][6] = {
  {0}, {1.0 / 5}, {3.0 / 40, 9.0 / 40}, {44.0 / 45, -56.0 / 15, 32.0 / 9},
  {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729},
  {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656},
  {35.0 / 384, 0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84}};
static const double mascot_dp_e[7] = {-71.0 / 57600, 0, 71.0 / 16695, -71.0 / 1920, 17253.0 / 339200,
                                      -22.0 / 525, 1.0 / 40};
static const double mascot_dp_p[7][4] = {
  {1, -8048581381.0 / 2820520608, 8663915743.0 / 2820520608, -12715105075.0 / 11282082432},
  {0, 0, 0, 0},
  {0, 131558114200.0 / 32700410799, -68118460800.0 / 10900136933, 87487479700.0 / 32700410799},
  {0, -1754552775.0 / 470086768, 14199869525.0 / 1410260304, -10690763975.0 / 1880347072},
  {0, 127303824393.0 / 49829197408, -318862633887.0 / 49829197408, 701980252875.0 / 199316789632},
  {0, -282668133.0 / 205662961, 2019193451.0 / 616988883, -1453857185.0 / 822651844},
  {0, 40617522.0 / 29380423, -110615467.0 / 29380423, 69997945.0 / 29380423}};

typedef struct {
  casadi_real k[7][NW], y[NW], ynew[NW], q[4][NW];
} mascot_dp_work;

#ifndef MASCOT_SIM_LIBRARY
static long mascot_dp_evals = 0; /* RHS evaluations of the last run (reported on exit) */
#endif

static double mascot_dp_rms(const casadi_real* v, const casadi_real* scale) {
  double s = 0;
  int j;
  for (j = 0; j < NW; ++j) s += (v[j] / scale[j]) * (v[j] / scale[j]);
  return sqrt(s / NW);
}

/* scipy's select_initial_step for an error estimator of order q - 1, from (t, w) with f = f(t, w), into *h;
 * work vectors scale, y and df (NW each); one RHS evaluation. Shared by mascot_ros.h. */
static int mascot_dp_select_step(double t, const casadi_real* w, const casadi_real* f, double rtol, double atol, int q,
                                 double* h, mascot_sim_work* k, casadi_real* scale, casadi_real* y, casadi_real* df) {
  double d0, d1, d2, h0, h1;
  int j;
  for (j = 0; j < NW; ++j) scale[j] = atol + fabs(w[j]) * rtol;
  d0 = mascot_dp_rms(w, scale);
  d1 = mascot_dp_rms(f, scale);
  h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
  for (j = 0; j < NW; ++j) y[j] = w[j] + h0 * f[j];
  if (mascot_sim_rhs(t + h0, y, df, k)) return 1;
  for (j = 0; j < NW; ++j) df[j] -= f[j];
  d2 = mascot_dp_rms(df, scale) / h0;
  h1 = (d1 <= 1e-15 && d2 <= 1e-15) ? (h0 * 1e-3 > 1e-6 ? h0 * 1e-3 : 1e-6)
                                     : pow(0.01 / (d1 > d2 ? d1 : d2), 1.0 / q);
  *h = 100 * h0 < h1 ? 100 * h0 : h1;
  return 0;
}

/* the initial step of Dormand-Prince (error estimator of order 4) */
static int mascot_dp_initial(double t, const casadi_real* w, const casadi_real* f, double rtol, double atol,
                             double* h, mascot_sim_work* k, mascot_dp_work* d) {
  return mascot_dp_select_step(t, w, f, rtol, atol, 5, h, k, d->ynew, d->y, d->k[1]);
}

#if defined(_OPENMP) && !defined(MASCOT_SIM_LIBRARY)
/* mascot_dp_stages on mascot_sim_threads threads, in one parallel region: per stage each thread takes its agents'
 * right-hand sides and then those agents' own rows of the next stage's argument, into the other of two buffers
 * (the neighbours still read this stage's); one barrier per stage. The last argument, the 5th-order solution, lands
 * in d->ynew. The scaled errors are written per row and summed after the region in row order, as on one thread:
 * the same bits for any number of threads. */
static int mascot_dp_stages_threads(double t, double hh, const casadi_real* w, double rtol, double atol,
                                    mascot_sim_work* k, mascot_dp_work* d) {
  static casadi_real other[NW];
  int bad = 0;
#pragma omp parallel num_threads(mascot_sim_threads) reduction(|| : bad)
  {
    mascot_sim_work* kt = mascot_sim_my_work(k);
    int s, i;
    for (s = 0; s < 7; ++s) { /* s = 0: only stage 1's argument (k[0] = f(t, w) is known) */
      casadi_real* in = (s % 2 == 1) ? other : d->ynew; /* stage s's argument: 1, 3, 5 in other; 2, 4, 6 in ynew */
      casadi_real* next = (s % 2 == 1) ? d->ynew : other;
      const double ts = s == 6 ? t + hh : t + mascot_dp_c[s] * hh;
      if (s > 0) bad = bad || mascot_sim_leader(ts, kt) != 0;
#pragma omp for schedule(static)
      for (i = 0; i < MASCOT_NET_N; ++i) {
        const mascot_net_agent* a = &mascot_net_agents[i];
        const int lo[2] = {a->x_off, a->xi_off}, n[2] = {MASCOT_NET_NX, a->nxi};
        int part, j, l;
        if (s > 0 && !bad) bad = mascot_sim_agent_rhs(i, ts, in, d->k[s], kt) != 0;
        for (part = 0; part < 2; ++part)
          for (j = lo[part]; j < lo[part] + n[part]; ++j) {
            if (s < 6) { /* the argument of stage s + 1 */
              double acc = 0;
              for (l = 0; l < s + 1; ++l) acc += mascot_dp_a[s + 1][l] * d->k[l][j];
              next[j] = w[j] + hh * acc;
            } else { /* the scaled error of the step (ynew is the 5th-order solution: stage 6's argument) */
              double e = 0, sc = atol + rtol * (fabs(w[j]) > fabs(d->ynew[j]) ? fabs(w[j]) : fabs(d->ynew[j]));
              for (l = 0; l < 7; ++l) e += mascot_dp_e[l] * d->k[l][j];
              d->y[j] = hh * e / sc;
            }
          }
      }
    }
  }
  return bad;
}
#endif

/* one accepted step from (t, w, f = k[0]) of size at most *h; sets *hd to the step done */
static int mascot_dp_step(double t, double t_end, casadi_real* w, double rtol, double atol, double* h,
                          double* done, mascot_sim_work* k, mascot_dp_work* d, long* evals) {
  int rejected = 0, s, l, j;
  for (;;) {
    double hh = *h, err, fac, tn;
    if (t + hh > t_end) hh = t_end - t;
    if (hh < 10 * (nextafter(t, INFINITY) - t)) return 1; /* step too small */
    tn = t + hh;
#if defined(_OPENMP) && !defined(MASCOT_SIM_LIBRARY)
    if (mascot_sim_threads > 1) {
      if (mascot_dp_stages_threads(t, hh, w, rtol, atol, k, d)) return 1;
      *evals += 6;
    } else
#endif
    {
      for (s = 1; s < 7; ++s) {
        for (j = 0; j < NW; ++j) {
          double acc = 0;
          for (l = 0; l < s; ++l) acc += mascot_dp_a[s][l] * d->k[l][j];
          d->ynew[j] = w[j] + hh * acc;
        }
        if (mascot_sim_rhs(s == 6 ? tn : t + mascot_dp_c[s] * hh, d->ynew, d->k[s], k)) return 1;
        ++*evals;
      }
      for (j = 0; j < NW; ++j) { /* error estimate, scaled, into y (w is still the old state) */
        double e = 0, sc = atol + rtol * (fabs(w[j]) > fabs(d->ynew[j]) ? fabs(w[j]) : fabs(d->ynew[j]));
        for (l = 0; l < 7; ++l) e += mascot_dp_e[l] * d->k[l][j];
        d->y[j] = hh * e / sc;
      }
    }
    err = 0;
    for (j = 0; j < NW; ++j) err += d->y[j] * d->y[j];
    err = sqrt(err / NW);
    if (err < 1) {
      fac = err == 0 ? 10 : 0.9 * pow(err, -0.2);
      if (fac > 10) fac = 10;
      if (rejected && fac > 1) fac = 1;
      *h = hh * fac;
      *done = hh;
      return 0;
    }
    fac = 0.9 * pow(err, -0.2);
    *h = hh * (fac > 0.2 ? fac : 0.2);
    rejected = 1;
  }
}

/* the continuous extension's coefficients q[p] = sum_s P[s][p] k_s of the step just taken */
static void mascot_dp_coefficients(mascot_dp_work* d) {
  int j, s, p;
  for (p = 0; p < 4; ++p)
    for (j = 0; j < NW; ++j) {
      double q = 0;
      for (s = 0; s < 7; ++s) q += mascot_dp_p[s][p] * d->k[s][j];
      d->q[p][j] = q;
    }
}

/* w(t + theta h) = w + h (q0 theta + q1 theta^2 + q2 theta^3 + q3 theta^4), into out */
static void mascot_dp_dense(const casadi_real* w, double h, double theta, const mascot_dp_work* d, casadi_real* out) {
  int j;
  for (j = 0; j < NW; ++j)
    out[j] = w[j] + h * theta * (d->q[0][j] + theta * (d->q[1][j] + theta * (d->q[2][j] + theta * d->q[3][j])));
}

#ifndef MASCOT_SIM_LIBRARY
/* mascot_dp_dense of a step (from w, of size h) for mascot_sim_step_samples */
typedef struct {
  const casadi_real* w;
  double h;
  const mascot_dp_work* d;
} mascot_dp_at;

static void mascot_dp_dense_at(const void* at, double theta, casadi_real* out) {
  const mascot_dp_at* a = (const mascot_dp_at*)at;
  mascot_dp_dense(a->w, a->h, theta, a->d, out);
}

/* the whole run: samples s = 1..samples at s * dt; returns the status of mascot_sim.c */
static int mascot_dp_run(FILE* f, mascot_sim_header* hd, casadi_real* w, double dt, long samples, double rtol,
                         double atol, double limit, long progress, mascot_sim_work* k) {
  static mascot_dp_work d;
  double t = 0, h, done, t_end = (double)samples * dt;
  long s = 1, evals = 1, j;
  if (mascot_sim_rhs(0, w, d.k[0], k) || mascot_dp_initial(0, w, d.k[0], rtol, atol, &h, k, &d)) return 3;
  evals = 2;
  hd->step = h;
  while (s <= samples) {
    if (mascot_dp_step(t, t_end, w, rtol, atol, &h, &done, k, &d, &evals)) return 3;
    hd->steps++;
    if (s <= samples && (double)s * dt < t + done) mascot_dp_coefficients(&d);
    {
      const mascot_dp_at at = {w, done, &d};
      const int status = mascot_sim_step_samples(f, hd, &s, samples, dt, t, done, d.ynew, mascot_dp_dense_at, &at,
                                                 limit, progress, k);
      if (status) return status;
    }
    for (j = 0; j < NW; ++j) { w[j] = d.ynew[j]; d.k[0][j] = d.k[6][j]; }
    t += done;
    mascot_dp_evals = evals;
    if (mascot_sim_stop) return 2;
  }
  mascot_dp_evals = evals;
  return 0;
}
#endif /* MASCOT_SIM_LIBRARY */
