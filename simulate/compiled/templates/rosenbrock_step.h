typedef struct {
  casadi_real u[MASCOT_ROS_SMAX][NW], f0[NW], f1[NW], ynew[NW], tmp[NW], y[NW], dr[MASCOT_ROS_HMAX][NW];
} mascot_ros_work;

typedef struct {
  long evals, jacobians, factorizations, rejected;
} mascot_ros_counts;

/* one accepted step from (t, w, f0 = f(t, w)) of size at most *h: the new state in d->ynew and *done the step
 * taken; *h the next step. The Jacobian is taken once at (t, w), the factorisation once per attempt. */
static int mascot_ros_step(double t, double t_end, const casadi_real* w, double rtol, double atol,
                           const mascot_ros_coef* co, double* h, double* done, mascot_ros_sys* S, mascot_sim_work* k,
                           mascot_ros_work* d, mascot_ros_counts* n) {
  int rejected = 0, s = co->s, i, l, j;
  if (mascot_ros_jacobian(t, w, S, k)) return 1;
  n->jacobians++;
  for (;;) {
    double hh = *h, err, fac;
    if (t + hh > t_end) hh = t_end - t;
    if (hh < 10 * (nextafter(t, INFINITY) - t)) return 1; /* step too small */
    n->factorizations++;
    if (mascot_ros_factor(hh * co->gamma, S)) { /* a zero pivot: a smaller step */
      *h = hh * 0.25;
      rejected = 1;
      n->rejected++;
      continue;
    }
    for (i = 0; i < s; ++i) { /* the stages, as vector updates (coefficients that are 0 skipped) */
      casadi_real* r = d->u[i];
      const double hgi = hh * co->gi[i];
      if (i == 0) {
        memcpy(r, d->f0, sizeof d->f0);
      } else {
        memcpy(d->tmp, w, sizeof d->tmp);
        for (l = 0; l < i; ++l) {
          const double a = co->a[i][l];
          const casadi_real* ul = d->u[l];
          if (a != 0)
            for (j = 0; j < NW; ++j) d->tmp[j] += a * ul[j];
        }
        if (mascot_sim_rhs(t + co->alpha[i] * hh, d->tmp, r, k)) return 1;
        n->evals++;
      }
      if (hgi != 0)
        for (j = 0; j < NW; ++j) r[j] += hgi * S->ft[j];
      for (l = 0; l < i; ++l) {
        const double c = co->c[i][l] / hh;
        const casadi_real* ul = d->u[l];
        if (c != 0)
          for (j = 0; j < NW; ++j) r[j] += c * ul[j];
      }
      mascot_ros_solve(S, r, d->y);
    }
    memcpy(d->ynew, w, sizeof d->ynew); /* y1 into ynew, the error estimate into y */
    memset(d->y, 0, sizeof d->y);
    for (l = 0; l < s; ++l) {
      const double m = co->m[l], e = co->e[l];
      const casadi_real* ul = d->u[l];
      if (m != 0)
        for (j = 0; j < NW; ++j) d->ynew[j] += m * ul[j];
      if (e != 0)
        for (j = 0; j < NW; ++j) d->y[j] += e * ul[j];
    }
    for (j = 0; j < NW; ++j) { /* scaled */
      double sc = atol + rtol * (fabs(w[j]) > fabs(d->ynew[j]) ? fabs(w[j]) : fabs(d->ynew[j]));
      d->tmp[j] = d->y[j] / sc;
    }
    err = 0;
    for (j = 0; j < NW; ++j) err += d->tmp[j] * d->tmp[j];
    err = sqrt(err / NW);
    if (err < 1) {
      fac = err == 0 ? 10 : 0.9 * pow(err, -1.0 / co->q);
      if (fac > 10) fac = 10;
      if (rejected && fac > 1) fac = 1;
      *h = hh * fac;
      *done = hh;
      return 0;
    }
    if (!isfinite(err)) fac = 0.2;
    else fac = 0.9 * pow(err, -1.0 / co->q);
    *h = hh * (fac > 0.2 ? fac : 0.2);
    rejected = 1;
    n->rejected++;
  }
}

/* the continuous extension's vectors d_r = sum_i H_ri u_i of the step just taken, into d->dr */
static void mascot_ros_coefficients(const mascot_ros_coef* co, mascot_ros_work* d) {
  int j, r, i;
  for (r = 0; r < co->nh; ++r)
    for (j = 0; j < NW; ++j) {
      double v = 0;
      for (i = 0; i < co->s; ++i) v += co->H[r][i] * d->u[i][j];
      d->dr[r][j] = v;
    }
}

/* the method's continuous extension at t + theta h of the step just taken (w -> d->ynew), into out */
static void mascot_ros_dense(const casadi_real* w, double theta, const mascot_ros_coef* co,
                             const mascot_ros_work* d, casadi_real* out) {
  int j, r;
  for (j = 0; j < NW; ++j) {
    double acc = 0;
    if (co->rodas_dense) {
      for (r = co->nh - 1; r >= 0; --r) acc = d->dr[r][j] + theta * acc;
      out[j] = (1 - theta) * w[j] + theta * (d->ynew[j] + (1 - theta) * acc);
    } else {
      for (r = co->nh - 1; r >= 0; --r) acc = theta * (d->dr[r][j] + acc);
      out[j] = w[j] + acc;
    }
  }
}

