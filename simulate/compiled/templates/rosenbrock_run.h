#ifndef MASCOT_SIM_LIBRARY
static mascot_ros_counts mascot_ros_last; /* the counts of the last run (reported on exit) */
static long mascot_ros_lu_nnz = 0, mascot_ros_j_nnz = 0;

/* the sparse Jacobian's pattern and the LU's symbolic fill into S, their sizes for the exit summary; 0, or 3
 * (the status of mascot_sim.c) when out of memory. Shared by mascot_auto.h. */
static int mascot_ros_start(mascot_ros_sys* S) {
  if (mascot_ros_setup(S)) {
    fprintf(stderr, "mascot_sim: out of memory for the sparse Jacobian\n");
    mascot_ros_free(S);
    return 3;
  }
  mascot_ros_j_nnz = S->nnz;
  mascot_ros_lu_nnz = S->fnnz;
  return 0;
}

/* mascot_ros_dense of a step (from w) for mascot_sim_step_samples; shared by mascot_auto.h */
typedef struct {
  const casadi_real* w;
  const mascot_ros_coef* co;
  const mascot_ros_work* d;
} mascot_ros_at;

static void mascot_ros_dense_at(const void* at, double theta, casadi_real* out) {
  const mascot_ros_at* a = (const mascot_ros_at*)at;
  mascot_ros_dense(a->w, theta, a->co, a->d, out);
}

/* the whole run: samples s = 1..samples at s * dt; returns the status of mascot_sim.c (3 also when out of memory) */
static int mascot_ros_run(FILE* f, mascot_sim_header* hd, casadi_real* w, double dt, long samples, double rtol,
                          double atol, double limit, long progress, const mascot_ros_coef* co, mascot_sim_work* k) {
  static mascot_ros_work d;
  static mascot_ros_sys S;
  mascot_ros_counts* n = &mascot_ros_last;
  double t = 0, h, done, t_end = (double)samples * dt;
  long s = 1, j;
  int status = 0;
  if (mascot_ros_start(&S)) return 3;
  if (mascot_sim_rhs(0, w, d.f0, k)) status = 3;
  n->evals = 1;
  if (!status && mascot_dp_select_step(0, w, d.f0, rtol, atol, co->q, &h, k, d.ynew, d.y, d.tmp)) status = 3;
  if (!status) n->evals++;
  if (!status) hd->step = h;
  while (!status && s <= samples) {
    if (mascot_ros_step(t, t_end, w, rtol, atol, co, &h, &done, &S, k, &d, n) ||
        mascot_sim_rhs(t + done, d.ynew, d.f1, k)) { status = 3; break; }
    n->evals++;
    hd->steps++;
    if (s <= samples && (double)s * dt < t + done) mascot_ros_coefficients(co, &d);
    {
      const mascot_ros_at at = {w, co, &d};
      status = mascot_sim_step_samples(f, hd, &s, samples, dt, t, done, d.ynew, mascot_ros_dense_at, &at, limit,
                                       progress, k);
    }
    if (status) break;
    for (j = 0; j < NW; ++j) { w[j] = d.ynew[j]; d.f0[j] = d.f1[j]; }
    t += done;
    if (mascot_sim_stop) status = 2;
  }
  mascot_ros_free(&S);
  return status;
}
#endif /* MASCOT_SIM_LIBRARY */
