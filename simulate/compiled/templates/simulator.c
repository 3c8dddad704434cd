/* mascot_sim.c: the closed loop of the generated design, fixed-step classical RK4.
 *
 * Usage: mascot_sim [-i INPUTS.bin] [-s SIGNALS] [-t THREADS] [-a EVERY] OUT.bin [STEP EVERY SAMPLES [STATE_LIMIT
 *        [PROGRESS [RTOL ATOL [METHOD]]]]]
 *   -i INPUTS.bin  the runtime inputs: initial states x_i(0) and the plants' runtime
 *             parameters, replacing the defaults of mascot_inputs.h. Format (native byte
 *             order): char magic[8] = "MASCOTIN"; uint32 version = 1; uint32 nx0 = N n m;
 *             uint32 np = MASCOT_NET_NP; uint32 reserved; double x0[nx0]; double p[np].
 *   -s SIGNALS     what each sample's record holds besides t: a comma-separated list of
 *             w (the whole state), u (every controller's u_i), y (every y_i = x_i^1), yd (y^d),
 *             z1 (every consensus error z_i^1 of (16)); default w,u. Blocks are written in
 *             that order (w, u, y, yd, z1) whatever the order of the list.
 *   -t THREADS     evaluate the right-hand side over the agents on THREADS threads (built with -fopenmp;
 *             default 1). The same bits for every THREADS: each agent's rows are computed as in one thread.
 *   -a EVERY       also write the whole state w of sample 0, of every EVERY-th sample after it and of the
 *             last planned one (SAMPLES) to OUT.bin.states: the layout of OUT.bin with the signals w only
 *             (what the Lyapunov audit evaluates, without the states of every sample in OUT.bin).
 *   STEP      integration step h, s (default MASCOT_NET_STEP)
 *   EVERY     steps per output sample (default MASCOT_NET_EVERY): samples every EVERY * STEP s
 *   SAMPLES   output samples after t = 0 (default: the design's horizon)
 *   STATE_LIMIT  stop after the first sample with a non-finite value or max |w| above it (1e6); on exit
 *             "bad <j> <value>": that sample's first non-finite component, else its largest |w_j|
 *   PROGRESS  print "t <time>" on stdout every PROGRESS samples (0: never, the default)
 *   RTOL ATOL with RTOL > 0: adaptive Dormand-Prince 5(4) instead (mascot_dopri.h; the
 *             header's step is then its initial step). On exit "evals <n>" (RHS evaluations).
 *   METHOD    with RTOL > 0: rk45 (the default, Dormand-Prince) or a Rosenbrock method of
 *             mascot_ros.h (rodas5p, rodas4p2, rodas4, ros34pw2: the sparse closed-loop Jacobian and LU); these
 *             also print "jacobians <n>", "factorizations <n>", "rejected <n>" and
 *             "nonzeros <J> <LU>" (of the Jacobian and of its LU factors) on exit; or auto (mascot_auto.h:
 *             Dormand-Prince while not stiff, Rodas5P while stiff), which prints those and
 *             "auto <Dormand-Prince steps> <Rodas5P steps> <switches>"; or vern6 (mascot_vern.h: Verner's
 *             6(5) pair with its 6th-order interpolant, for tight tolerances), which prints "evals <n>".
 *
 * Right-hand side (as mascot.symbolic.closed_loop): y^d(t) = leader(t); for every agent i
 * the outputs y_j = x_j^1 of its neighbours (CSR table, increasing j) are gathered, the
 * controller gives u_i and dxi_i, the plant (1) gives dx_i (with agent i's runtime
 * parameters mascot_net_p + p_off). The step (as
 * mascot.symbolic.integrators.rk4_step): k1 = f(t, w), k2 = f(t + h/2, w + h/2 k1),
 * k3 = f(t + h/2, w + h/2 k2), k4 = f(t + h, w + h k3), w += h/6 (k1 + 2 k2 + 2 k3 + k4).
 * Sample k is at t = k * EVERY * STEP; within a sample t advances by h per step.
 *
 * OUT.bin (little-endian on the usual hosts; native byte order):
 *   header, 72 bytes: char magic[8] = "MASCOTTR"; uint32 version = 3; uint32 nw;
 *     uint64 samples written (w(0) included); double step; double output_step;
 *     uint64 steps taken; int32 status (0 done, 1 stopped at a bad sample, 2 stopped by a
 *     signal, 3 evaluation error, -1 still running / killed); uint32 record length
 *     (doubles); double state_limit; uint32 signals (bits: 1 w, 2 u, 4 y, 8 yd, 16 z1);
 *     uint32 reserved = 0
 *   then one record per sample: double t, then the selected blocks in this order: w[nw],
 *   u[N s] (u_1; u_2; ...: every controller at the sample's t and w, as the closed loop's
 *   signals), y[N m], yd[m], z1[N m].
 * Exit code: 0 done, 1 bad sample (diverged), 2 usage or I/O error, 3 evaluation error, 130 signal.
 * mascot_sim --batch FILE runs many such runs in one process (mascot_sim_batch below).
 *
 * Compiled with -DMASCOT_SIM_LIBRARY (as the closed-loop FMU's fmu_closed_loop.c includes it) this
 * file is only the closed loop: the work, the right-hand side, the RK4 step, the initial state, the
 * controls and the Dormand-Prince step of mascot_dopri.h, all static and reading the runtime inputs
 * through the work's x0 and p pointers; no main, no file output, no signal handler (and no Rosenbrock
 * method unless MASCOT_SIM_ROS is defined too).
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#ifndef MASCOT_SIM_LIBRARY
#include <signal.h>
#endif

#if defined(_OPENMP) && !defined(MASCOT_SIM_LIBRARY)
#include <omp.h>
#endif
#include "mascot_network.h"
#include "mascot_inputs.h"

#define NW MASCOT_NET_NW
#define NU (MASCOT_NET_N * MASCOT_NET_S)
#define NY (MASCOT_NET_N * MASCOT_NET_M)

typedef struct {
  const casadi_real* arg[MASCOT_NET_SZ_ARG];
  casadi_real* res[MASCOT_NET_SZ_RES];
  casadi_int iw[MASCOT_NET_SZ_IW];
  casadi_real w[MASCOT_NET_SZ_W];
  casadi_real yd[MASCOT_NET_M];
  casadi_real xn[MASCOT_NET_NXN_MAX];
  casadi_real u[MASCOT_NET_S > 0 ? MASCOT_NET_S : 1];
  casadi_real k1[NW], k2[NW], k3[NW], k4[NW], tmp[NW], tmp2[NW]; /* tmp2: the threaded RK4's second buffer */
  casadi_real us[NU > 0 ? NU : 1], dxi[NW]; /* a sample's u, and the controllers' unused dxi */
  casadi_real z1[NY];                       /* a sample's z^1 */
  const casadi_real* x0; /* the runtime inputs: every x_i(0) (N * NX values) ... */
  const casadi_real* p;  /* ... and the plants' parameter table (MASCOT_NET_NP values) */
} mascot_sim_work;

#ifndef MASCOT_SIM_LIBRARY
static volatile sig_atomic_t mascot_sim_stop = 0;
static void mascot_sim_on_signal(int sig) { (void)sig; mascot_sim_stop = 1; }
#endif

static int mascot_sim_leader(casadi_real t, mascot_sim_work* k) {
  k->arg[0] = &t;
  k->res[0] = k->yd;
  return MASCOT_NET_LEADER(k->arg, k->res, k->iw, k->w, 0);
}

static void mascot_sim_gather(int i, const casadi_real* w, mascot_sim_work* k) {
  int e, l;
  for (e = mascot_net_row_ptr[i]; e < mascot_net_row_ptr[i + 1]; ++e) {
    const casadi_real* y = w + mascot_net_agents[mascot_net_col[e]].x_off;
    casadi_real* dst = k->xn + (e - mascot_net_row_ptr[i]) * MASCOT_NET_M;
    for (l = 0; l < MASCOT_NET_M; ++l) dst[l] = y[l];
  }
}

/* agent i's local inputs x_i, its neighbours' y_j (and y^d when pinned: k->yd already y^d(t)) into
 * k->arg[0..]; the number of arguments set (the controller, its init and its z^1 Function start so) */
static int mascot_sim_local_args(int i, const casadi_real* w, mascot_sim_work* k) {
  const mascot_net_agent* a = &mascot_net_agents[i];
  int n = 0;
  mascot_sim_gather(i, w, k);
  k->arg[n++] = w + a->x_off;
  k->arg[n++] = k->xn;
  if (a->pinned) k->arg[n++] = k->yd;
  return n;
}

/* agent i's controller at w (k->yd already y^d(t)): u into u, d xi_i / dt into dxi + xi_off */
static int mascot_sim_ctrl(int i, const casadi_real* w, casadi_real* u, casadi_real* dxi, mascot_sim_work* k) {
  const mascot_net_agent* a = &mascot_net_agents[i];
  int n = mascot_sim_local_args(i, w, k);
  k->arg[n++] = w + a->xi_off;
  k->res[0] = u;
  k->res[1] = dxi + a->xi_off;
  return a->ctrl(k->arg, k->res, k->iw, k->w, 0);
}

/* agent i's rows of dw = f(t, w): its controller's d xi_i / dt and its plant's dx_i (k->yd already y^d(t)) */
static int mascot_sim_agent_rhs(int i, casadi_real t, const casadi_real* w, casadi_real* dw, mascot_sim_work* k) {
  const mascot_net_agent* a = &mascot_net_agents[i];
  if (mascot_sim_ctrl(i, w, k->u, dw, k)) return 1;
  k->arg[0] = &t;
  k->arg[1] = w + a->x_off;
  k->arg[2] = k->u;
  k->arg[3] = k->p + a->p_off;
  k->res[0] = dw + a->x_off;
  return a->plant(k->arg, k->res, k->iw, k->w, 0);
}

#if defined(_OPENMP) && !defined(MASCOT_SIM_LIBRARY)
/* Threads over the agents (-t THREADS, compiled with -fopenmp): agent i's rows of dw are written by one thread
 * from w alone, with the same operations in the same order as in one thread, so the result is the same bits for
 * any number of threads. Thread 0 uses the caller's work; every other thread its own (its scratch and its y^d). */
#define MASCOT_SIM_MAX_THREADS 64
static int mascot_sim_threads = 1;
static mascot_sim_work* mascot_sim_thread_work[MASCOT_SIM_MAX_THREADS];

static int mascot_sim_set_threads(int n) {
  int j;
  if (n < 1 || n > MASCOT_SIM_MAX_THREADS) return 1;
  for (j = 1; j < n; ++j)
    if (!mascot_sim_thread_work[j] && !(mascot_sim_thread_work[j] = (mascot_sim_work*)calloc(1, sizeof(mascot_sim_work))))
      return 1;
  mascot_sim_threads = n;
  return 0;
}

/* inside a parallel region: this thread's work (thread 0 the caller's), reading the caller's runtime inputs */
static mascot_sim_work* mascot_sim_my_work(mascot_sim_work* k) {
  const int me = omp_get_thread_num();
  mascot_sim_work* kt = me == 0 ? k : mascot_sim_thread_work[me];
  kt->x0 = k->x0;
  kt->p = k->p;
  return kt;
}

static int mascot_sim_rhs_threads(casadi_real t, const casadi_real* w, casadi_real* dw, mascot_sim_work* k) {
  int bad = 0;
#pragma omp parallel num_threads(mascot_sim_threads) reduction(|| : bad)
  {
    mascot_sim_work* kt = mascot_sim_my_work(k);
    int i;
    bad = mascot_sim_leader(t, kt) != 0;
#pragma omp for schedule(static)
    for (i = 0; i < MASCOT_NET_N; ++i)
      if (!bad) bad = mascot_sim_agent_rhs(i, t, w, dw, kt) != 0;
  }
  return bad;
}
#endif

/* dw = f(t, w) */
static int mascot_sim_rhs(casadi_real t, const casadi_real* w, casadi_real* dw, mascot_sim_work* k) {
  int i;
#if defined(_OPENMP) && !defined(MASCOT_SIM_LIBRARY)
  if (mascot_sim_threads > 1) return mascot_sim_rhs_threads(t, w, dw, k);
#endif
  if (mascot_sim_leader(t, k)) return 1;
  for (i = 0; i < MASCOT_NET_N; ++i)
    if (mascot_sim_agent_rhs(i, t, w, dw, k)) return 1;
  return 0;
}

#if defined(_OPENMP) && !defined(MASCOT_SIM_LIBRARY)
/* mascot_sim_step on mascot_sim_threads threads in one parallel region: per stage, each thread takes its agents'
 * right-hand sides and then the vector update of those agents' own rows (x_i and xi_i: every state is some
 * agent's) into the next stage's buffer, one barrier per stage (the next stage reads the neighbours' rows);
 * every value computed as in one thread. */
static int mascot_sim_step_threads(casadi_real t, casadi_real h, casadi_real* w, mascot_sim_work* k) {
  const casadi_real h2 = h / 2, h6 = h / 6;
  casadi_real* const stage[4] = {k->k1, k->k2, k->k3, k->k4};
  const casadi_real at[4] = {t, t + h2, t + h2, t + h}, to_next[3] = {h2, h2, h};
  int bad = 0;
#pragma omp parallel num_threads(mascot_sim_threads) reduction(|| : bad)
  {
    mascot_sim_work* kt = mascot_sim_my_work(k);
    int s, i;
    for (s = 0; s < 4; ++s) {
      /* stage s reads w, tmp, tmp2, tmp and writes the next stage's input into the other buffer: a thread updating
       * its rows never overwrites rows another thread still reads in the same stage */
      const casadi_real* in = s == 0 ? w : s == 2 ? k->tmp2 : k->tmp;
      casadi_real* next = s == 1 ? k->tmp2 : k->tmp;
      casadi_real* out = stage[s];
      bad = bad || mascot_sim_leader(at[s], kt) != 0;
#pragma omp for schedule(static)
      for (i = 0; i < MASCOT_NET_N; ++i) {
        const mascot_net_agent* a = &mascot_net_agents[i];
        const int lo[2] = {a->x_off, a->xi_off}, n[2] = {MASCOT_NET_NX, a->nxi};
        int part, j;
        if (!bad) bad = mascot_sim_agent_rhs(i, at[s], in, out, kt) != 0;
        for (part = 0; part < 2; ++part)
          for (j = lo[part]; j < lo[part] + n[part]; ++j) {
            if (s < 3) next[j] = w[j] + to_next[s] * out[j];
            else w[j] = w[j] + h6 * (k->k1[j] + 2 * k->k2[j] + 2 * k->k3[j] + k->k4[j]);
          }
      }
    }
  }
  return bad;
}
#endif

static int mascot_sim_step(casadi_real t, casadi_real h, casadi_real* w, mascot_sim_work* k) {
  const casadi_real h2 = h / 2, h6 = h / 6;
  int j;
#if defined(_OPENMP) && !defined(MASCOT_SIM_LIBRARY)
  if (mascot_sim_threads > 1) return mascot_sim_step_threads(t, h, w, k);
#endif
  if (mascot_sim_rhs(t, w, k->k1, k)) return 1;
  for (j = 0; j < NW; ++j) k->tmp[j] = w[j] + h2 * k->k1[j];
  if (mascot_sim_rhs(t + h2, k->tmp, k->k2, k)) return 1;
  for (j = 0; j < NW; ++j) k->tmp[j] = w[j] + h2 * k->k2[j];
  if (mascot_sim_rhs(t + h2, k->tmp, k->k3, k)) return 1;
  for (j = 0; j < NW; ++j) k->tmp[j] = w[j] + h * k->k3[j];
  if (mascot_sim_rhs(t + h, k->tmp, k->k4, k)) return 1;
  for (j = 0; j < NW; ++j) w[j] = w[j] + h6 * (k->k1[j] + 2 * k->k2[j] + 2 * k->k3[j] + k->k4[j]);
  return 0;
}

/* w(t0): x_i(t0) = k->x0 (the runtime inputs), xi_i(t0) from each controller's init at y^d(t0) */
static int mascot_sim_initial(casadi_real t0, casadi_real* w, mascot_sim_work* k) {
  int i, l;
  if (mascot_sim_leader(t0, k)) return 1;
  for (i = 0; i < MASCOT_NET_N; ++i) {
    const mascot_net_agent* a = &mascot_net_agents[i];
    for (l = 0; l < MASCOT_NET_NX; ++l) w[a->x_off + l] = k->x0[i * MASCOT_NET_NX + l];
  }
  for (i = 0; i < MASCOT_NET_N; ++i) {
    const mascot_net_agent* a = &mascot_net_agents[i];
    mascot_sim_local_args(i, w, k);
    k->res[0] = w + a->xi_off;
    if (a->init(k->arg, k->res, k->iw, k->w, 0)) return 1;
  }
  return 0;
}

#ifndef MASCOT_SIM_LIBRARY
/* the first bad sample's component (as mascot.simulate.simulation._first_bad names it: the first
 * non-finite one, else the largest |w_j|) and its value, printed on exit ("bad <j> <value>") */
static long mascot_sim_bad_component = -1;
static double mascot_sim_bad_value = 0;

static void mascot_sim_note_bad(const casadi_real* w) {
  int j, worst = 0;
  for (j = 0; j < NW; ++j)
    if (!isfinite(w[j])) { worst = j; break; }
    else if (fabs(w[j]) > fabs(w[worst])) worst = j;
  mascot_sim_bad_component = worst;
  mascot_sim_bad_value = (double)w[worst];
}
#endif

static int mascot_sim_bad(const casadi_real* w, double limit) {
  int j;
  for (j = 0; j < NW; ++j)
    if (!isfinite(w[j]) || fabs(w[j]) > limit) {
#ifndef MASCOT_SIM_LIBRARY
      if (mascot_sim_bad_component < 0) mascot_sim_note_bad(w);
#endif
      return 1;
    }
  return 0;
}

/* every u_i at (t, w) into k->us: the controllers alone */
static int mascot_sim_controls(casadi_real t, const casadi_real* w, mascot_sim_work* k) {
  int i;
  if (mascot_sim_leader(t, k)) return 1;
  for (i = 0; i < MASCOT_NET_N; ++i)
    if (mascot_sim_ctrl(i, w, k->us + i * MASCOT_NET_S, k->dxi, k)) return 1;
  return 0;
}

/* every z_i^1 of (16) at w (k->yd already y^d(t)) into k->z1 (the -s z1 signal, the closed-loop FMU's z1) */
static int mascot_sim_consensus(const casadi_real* w, mascot_sim_work* k) {
  int i;
  for (i = 0; i < MASCOT_NET_N; ++i) {
    const mascot_net_agent* a = &mascot_net_agents[i];
    mascot_sim_local_args(i, w, k);
    k->res[0] = k->z1 + i * MASCOT_NET_M;
    if (a->z1(k->arg, k->res, k->iw, k->w, 0)) return 1;
  }
  return 0;
}

#ifndef MASCOT_SIM_LIBRARY
typedef struct {
  char magic[8];
  uint32_t version, nw;
  uint64_t samples;
  double step, output_step;
  uint64_t steps;
  int32_t status;
  uint32_t record;
  double state_limit;
  uint32_t signals, reserved;
} mascot_sim_header;

/* the record's blocks (-s) */
#define MASCOT_SIG_W 1u
#define MASCOT_SIG_U 2u
#define MASCOT_SIG_Y 4u
#define MASCOT_SIG_YD 8u
#define MASCOT_SIG_Z1 16u
static unsigned mascot_sim_signals = MASCOT_SIG_W | MASCOT_SIG_U;
/* -a EVERY: the states file (NULL without -a), its header, EVERY, the planned last sample and the next record's index */
static FILE* mascot_sim_states_f = NULL;
static mascot_sim_header mascot_sim_states_hd;
static long mascot_sim_states_every = 0, mascot_sim_states_last = 0, mascot_sim_record_index = 0;

/* the doubles of one record with the blocks sig */
static uint32_t mascot_sim_record_size(unsigned sig) {
  int n = 1 + (sig & MASCOT_SIG_W ? NW : 0) + (sig & MASCOT_SIG_U ? NU : 0) + (sig & MASCOT_SIG_Y ? NY : 0) +
          (sig & MASCOT_SIG_YD ? MASCOT_NET_M : 0) + (sig & MASCOT_SIG_Z1 ? NY : 0);
  return (uint32_t)n;
}

/* the bits of a -s list; 0 when it names something else (or nothing) */
static unsigned mascot_sim_parse_signals(const char* list) {
  static const char* names[] = {"w", "u", "y", "yd", "z1"};
  unsigned sig = 0;
  const char* at = list;
  while (*at) {
    size_t len = strcspn(at, ",");
    int q, found = 0;
    for (q = 0; q < 5; ++q)
      if (strlen(names[q]) == len && strncmp(at, names[q], len) == 0) { sig |= 1u << q; found = 1; }
    if (!found) return 0;
    at += len;
    if (*at == ',') ++at;
  }
  return sig;
}

static int mascot_sim_write_header(FILE* f, const mascot_sim_header* hd) {
  long at = ftell(f);
  if (fseek(f, 0, SEEK_SET) || fwrite(hd, sizeof *hd, 1, f) != 1) return 1;
  return at > 0 ? fseek(f, at, SEEK_SET) : 0;
}

/* one record: t and the blocks of mascot_sim_signals at (t, w); 0 ok, 3 evaluation error, 4 write error */
static int mascot_sim_record(FILE* f, double t, const casadi_real* w, mascot_sim_work* k) {
  static double rec[1 + NW + NU + NY + MASCOT_NET_M + NY];
  const unsigned sig = mascot_sim_signals;
  size_t n = 0;
  int i, j;
  if (sig & MASCOT_SIG_U) {
    if (mascot_sim_controls(t, w, k)) return 3; /* y^d(t) too */
  } else if ((sig & (MASCOT_SIG_YD | MASCOT_SIG_Z1)) && mascot_sim_leader(t, k)) {
    return 3;
  }
  if ((sig & MASCOT_SIG_Z1) && mascot_sim_consensus(w, k)) return 3;
  rec[n++] = t;
  if (sig & MASCOT_SIG_W)
    for (j = 0; j < NW; ++j) rec[n++] = (double)w[j];
  if (sig & MASCOT_SIG_U)
    for (j = 0; j < NU; ++j) rec[n++] = (double)k->us[j];
  if (sig & MASCOT_SIG_Y)
    for (i = 0; i < MASCOT_NET_N; ++i)
      for (j = 0; j < MASCOT_NET_M; ++j) rec[n++] = (double)w[mascot_net_agents[i].x_off + j];
  if (sig & MASCOT_SIG_YD)
    for (j = 0; j < MASCOT_NET_M; ++j) rec[n++] = (double)k->yd[j];
  if (sig & MASCOT_SIG_Z1)
    for (j = 0; j < NY; ++j) rec[n++] = (double)k->z1[j];
  if (fwrite(rec, sizeof(double), n, f) != n) return 4;
  if (mascot_sim_states_f && (mascot_sim_record_index % mascot_sim_states_every == 0 ||
                              mascot_sim_record_index == mascot_sim_states_last)) {
    rec[0] = t;
    for (j = 0; j < NW; ++j) rec[1 + j] = (double)w[j];
    if (fwrite(rec, sizeof(double), 1 + NW, mascot_sim_states_f) != 1 + NW) return 4;
    mascot_sim_states_hd.samples++;
  }
  ++mascot_sim_record_index;
  return 0;
}

/* An adaptive method's continuous extension in the step just taken, at t + theta h, into out (its data in at). */
typedef void (*mascot_sim_dense_fn)(const void* at, double theta, casadi_real* out);

/* The samples *s, *s + 1, ... at *s dt that the step (t, t + done] just taken holds (up to a relative 1e-12 past
 * its end): the step's end is ynew itself, a sample inside it dense(at, theta). Each is recorded, counted in hd,
 * checked against limit and reported every progress samples, as the fixed-step loop does. Returns 0, 1 after a
 * bad sample, or mascot_sim_record's status; *s is then the next sample to record. One rule for every adaptive
 * method (mascot_dopri.h, mascot_ros.h, mascot_auto.h, mascot_vern.h). */
static int mascot_sim_step_samples(FILE* f, mascot_sim_header* hd, long* s, long samples, double dt, double t,
                                   double done, const casadi_real* ynew, mascot_sim_dense_fn dense, const void* at,
                                   double limit, long progress, mascot_sim_work* k) {
  static casadi_real out[NW];
  int status;
  for (; *s <= samples && (double)*s * dt <= (t + done) * (1 + 1e-12); ++*s) {
    const double ts = (double)*s * dt;
    if (ts >= t + done) memcpy(out, ynew, sizeof out);
    else dense(at, (ts - t) / done, out);
    if ((status = mascot_sim_record(f, ts, out, k))) return status;
    hd->samples++;
    if (mascot_sim_bad(out, limit)) return 1;
    if (progress > 0 && *s % progress == 0) { printf("t %.17g\n", ts); fflush(stdout); }
  }
  return 0;
}

#endif /* MASCOT_SIM_LIBRARY */

#include "mascot_dopri.h"
#if !defined(MASCOT_SIM_LIBRARY) || defined(MASCOT_SIM_ROS)
#include "mascot_ros.h"
#endif
#ifndef MASCOT_SIM_LIBRARY
#include "mascot_auto.h"
#include "mascot_vern.h"
#endif

#ifndef MASCOT_SIM_LIBRARY
/* Replace mascot_net_x0 and mascot_net_p with the values of PATH (format above); 0 on success. */
static int mascot_sim_inputs(const char* path) {
  struct { char magic[8]; uint32_t version, nx0, np, reserved; } hd;
  FILE* f = fopen(path, "rb");
  size_t nx0 = (size_t)MASCOT_NET_N * MASCOT_NET_NX, np = MASCOT_NET_NP, j;
  double v;
  int bad = 0;
  if (!f) { perror(path); return 1; }
  if (fread(&hd, sizeof hd, 1, f) != 1 || memcmp(hd.magic, "MASCOTIN", 8) || hd.version != 1) {
    fprintf(stderr, "%s: not a mascot runtime inputs file\n", path);
    fclose(f);
    return 1;
  }
  if (hd.nx0 != nx0 || hd.np != np) {
    fprintf(stderr, "%s: %u initial-state and %u parameter values, this simulator takes %u and %u\n", path,
            (unsigned)hd.nx0, (unsigned)hd.np, (unsigned)nx0, (unsigned)np);
    fclose(f);
    return 1;
  }
  for (j = 0; j < nx0 && !bad; ++j) { bad = fread(&v, sizeof v, 1, f) != 1; mascot_net_x0[j] = v; }
  for (j = 0; j < np && !bad; ++j) { bad = fread(&v, sizeof v, 1, f) != 1; mascot_net_p[j] = v; }
  if (!bad && fgetc(f) != EOF) bad = 1;
  if (bad) fprintf(stderr, "%s: wrong length for %u + %u values\n", path, (unsigned)nx0, (unsigned)np);
  fclose(f);
  return bad;
}

/* one run with the arguments of the usage line; its exit code */
static int mascot_sim_main(int argc, char** argv) {
  static mascot_sim_work work; /* the simulator's own state, not part of the controller API */
  static casadi_real w[NW];
  mascot_sim_header hd;
  double h = MASCOT_NET_STEP, limit = 1e6, reltol = 0, abstol = 0, t;
  long every = MASCOT_NET_EVERY, samples, progress = 0, s, j;
  int status = 0, ros = 0, verner = 0;
  mascot_ros_coef co;
  FILE* f;
  work.x0 = mascot_net_x0;
  work.p = mascot_net_p;
  static char states_path[4096];
  mascot_sim_states_f = NULL;
  mascot_sim_states_every = 0;
  mascot_sim_record_index = 0;
  while (argc >= 3 && (strcmp(argv[1], "-i") == 0 || strcmp(argv[1], "-s") == 0 || strcmp(argv[1], "-t") == 0 ||
                       strcmp(argv[1], "-a") == 0)) {
    if (argv[1][1] == 'a' && (mascot_sim_states_every = atol(argv[2])) < 1) {
      fprintf(stderr, "%s: -a EVERY %s: a whole number >= 1\n", argv[0], argv[2]);
      return 2;
    }
    if (argv[1][1] == 't') {
      const int n = atoi(argv[2]);
#if defined(_OPENMP)
      if (mascot_sim_set_threads(n)) {
#else
      if (n != 1) {
#endif
        fprintf(stderr, "%s: THREADS %s: 1 to 64 threads (and more than 1 only when built with -fopenmp)\n", argv[0],
                argv[2]);
        return 2;
      }
    }
    if (argv[1][1] == 'i' && mascot_sim_inputs(argv[2])) return 2;
    if (argv[1][1] == 's' && !(mascot_sim_signals = mascot_sim_parse_signals(argv[2]))) {
      fprintf(stderr, "%s: unknown SIGNALS %s (a comma-separated list of w, u, y, yd, z1)\n", argv[0], argv[2]);
      return 2;
    }
    argv[2] = argv[0];
    argv += 2;
    argc -= 2;
  }
  if (argc != 2 && (argc < 5 || argc > 10 || argc == 8)) {
    fprintf(stderr, "usage: %s [-i INPUTS.bin] [-s SIGNALS] [-t THREADS] [-a EVERY] OUT.bin [STEP EVERY SAMPLES [STATE_LIMIT [PROGRESS "
                    "[RTOL ATOL [METHOD]]]]]\n", argv[0]);
    return 2;
  }
  if (argc == 10 && strcmp(argv[9], "vern6") == 0) {
    verner = 1;
  } else if (argc == 10 && strcmp(argv[9], "rk45") != 0) {
    const int automatic = strcmp(argv[9], "auto") == 0;
    if (mascot_ros_method(automatic ? "rodas5p" : argv[9], &co)) {
      fprintf(stderr, "%s: unknown METHOD %s (rk45, rodas5p, rodas4p2, rodas4, ros34pw2, auto, vern6)\n", argv[0],
              argv[9]);
      return 2;
    }
    ros = automatic ? 2 : 1;
  }
  samples = (long)floor(MASCOT_NET_T_FINAL / (MASCOT_NET_EVERY * MASCOT_NET_STEP) + 1e-9);
  if (argc >= 5) { h = atof(argv[2]); every = atol(argv[3]); samples = atol(argv[4]); }
  if (argc >= 6) limit = atof(argv[5]);
  if (argc >= 7) progress = atol(argv[6]);
  if (argc >= 9) { reltol = atof(argv[7]); abstol = atof(argv[8]); }
  if (!(h > 0) || every < 1 || samples < 0 || !(limit > 0) || reltol < 0 || (reltol > 0 && !(abstol > 0))) {
    fprintf(stderr, "%s: STEP, STATE_LIMIT (and ATOL with RTOL > 0) must be > 0, EVERY >= 1, SAMPLES >= 0\n",
            argv[0]);
    return 2;
  }
  f = fopen(argv[1], "wb");
  if (!f) { perror(argv[1]); return 2; }
  setvbuf(f, NULL, _IOFBF, 1 << 20); /* fewer, larger writes */
  memset(&hd, 0, sizeof hd);
  memcpy(hd.magic, "MASCOTTR", 8);
  hd.version = 3; hd.nw = NW; hd.step = h; hd.output_step = (double)every * h; hd.status = -1;
  hd.record = mascot_sim_record_size(mascot_sim_signals); hd.state_limit = limit; hd.signals = mascot_sim_signals;
  signal(SIGINT, mascot_sim_on_signal);
  signal(SIGTERM, mascot_sim_on_signal);
  if (mascot_sim_write_header(f, &hd)) { perror(argv[1]); return 2; }
  if (mascot_sim_states_every > 0) {
    if (snprintf(states_path, sizeof states_path, "%s.states", argv[1]) >= (int)sizeof states_path ||
        !(mascot_sim_states_f = fopen(states_path, "wb"))) {
      perror(states_path);
      fclose(f);
      return 2;
    }
    setvbuf(mascot_sim_states_f, NULL, _IOFBF, 1 << 20);
    mascot_sim_states_hd = hd;
    mascot_sim_states_hd.record = 1 + NW;
    mascot_sim_states_hd.signals = MASCOT_SIG_W;
    mascot_sim_states_last = samples;
    if (mascot_sim_write_header(mascot_sim_states_f, &mascot_sim_states_hd)) { perror(states_path); return 2; }
  }
  if (mascot_sim_initial(0, w, &work)) status = 3;
  if (!status) status = mascot_sim_record(f, 0.0, w, &work);
  hd.samples = status ? 0 : 1;
  if (!status && mascot_sim_bad(w, limit)) status = 1;
  if (!status && reltol > 0 && ros == 2)
    status = mascot_auto_run(f, &hd, w, hd.output_step, samples, reltol, abstol, limit, progress, &co, &work);
  else if (!status && reltol > 0 && ros)
    status = mascot_ros_run(f, &hd, w, hd.output_step, samples, reltol, abstol, limit, progress, &co, &work);
  else if (!status && reltol > 0 && verner)
    status = mascot_vn_run(f, &hd, w, hd.output_step, samples, reltol, abstol, limit, progress, &work);
  else if (!status && reltol > 0)
    status = mascot_dp_run(f, &hd, w, hd.output_step, samples, reltol, abstol, limit, progress, &work);
  for (s = 1; s <= samples && !status && reltol == 0; ++s) {
    t = (double)(s - 1) * hd.output_step;
    for (j = 0; j < every; ++j, t += h) {
      if (mascot_sim_step(t, h, w, &work)) { status = 3; break; }
      hd.steps++;
    }
    if (status) break;
    if ((status = mascot_sim_record(f, (double)s * hd.output_step, w, &work))) break;
    hd.samples++;
    if (mascot_sim_bad(w, limit)) status = 1;
    else if (mascot_sim_stop) status = 2;
    if (progress > 0 && s % progress == 0) { printf("t %.17g\n", (double)s * hd.output_step); fflush(stdout); }
  }
  hd.status = status == 4 ? 3 : status;
  if (ros && reltol > 0) {
    printf("evals %ld\njacobians %ld\nfactorizations %ld\nrejected %ld\nnonzeros %ld %ld\n", mascot_ros_last.evals,
           mascot_ros_last.jacobians, mascot_ros_last.factorizations, mascot_ros_last.rejected, mascot_ros_j_nnz,
           mascot_ros_lu_nnz);
    if (ros == 2)
      printf("auto %ld %ld %ld\n", mascot_auto_last.dp_steps, mascot_auto_last.ros_steps, mascot_auto_last.switches);
  } else {
    printf("evals %ld\n", reltol > 0 ? mascot_dp_evals : 4 * (long)hd.steps);
  }
  if (status == 1 && mascot_sim_bad_component >= 0)
    printf("bad %ld %.17g\n", mascot_sim_bad_component, mascot_sim_bad_value);
  if (mascot_sim_write_header(f, &hd) || fclose(f)) { perror(argv[1]); return 2; }
  if (mascot_sim_states_f) {
    FILE* g = mascot_sim_states_f;
    mascot_sim_states_f = NULL;
    mascot_sim_states_hd.status = hd.status;
    mascot_sim_states_hd.steps = hd.steps;
    mascot_sim_states_hd.step = hd.step;
    if (mascot_sim_write_header(g, &mascot_sim_states_hd) || fclose(g)) { perror(states_path); return 2; }
  }
  if (status == 4) { perror(argv[1]); return 2; }
  return status == 0 ? 0 : status == 1 ? 1 : status == 2 ? 130 : 3;
}
/* --batch FILE: the runs listed in FILE, one after the other in this process (a sweep's cases: one
 * process start for many runs). FILE holds each run's arguments of the usage line (without the
 * program name), one per line, and an empty line after each run. Every run starts from the
 * compiled defaults (signals w,u, the inputs of mascot_inputs.h unless it gives -i). After each
 * run "run <k> <exit code>" (k from 1) is printed, after that run's own lines. Exit 0 when FILE
 * was read to its end (whatever the runs' codes), 2 when it cannot be read, 130 on a signal. */
#define MASCOT_SIM_BATCH_ARGS 32
#define MASCOT_SIM_BATCH_LINE 4096
static int mascot_sim_batch(const char* prog, const char* path) {
  static casadi_real x0[MASCOT_NET_N * MASCOT_NET_NX], p[MASCOT_NET_NP > 0 ? MASCOT_NET_NP : 1];
  static char line[MASCOT_SIM_BATCH_LINE], store[MASCOT_SIM_BATCH_ARGS][MASCOT_SIM_BATCH_LINE];
  char* args[MASCOT_SIM_BATCH_ARGS + 1];
  FILE* f = fopen(path, "r");
  int n = 0, k = 0, rc;
  if (!f) { perror(path); return 2; }
  memcpy(x0, mascot_net_x0, sizeof x0);
  memcpy(p, mascot_net_p, sizeof p);
  args[0] = (char*)prog;
  while (fgets(line, sizeof line, f)) {
    size_t len = strlen(line);
    if (len == 0 || line[len - 1] != '\n') { fprintf(stderr, "%s: line too long or not ended\n", path); break; }
    line[--len] = '\0';
    if (len > 0) {
      if (n == MASCOT_SIM_BATCH_ARGS) { fprintf(stderr, "%s: too many arguments in run %d\n", path, k + 1); break; }
      memcpy(store[n], line, len + 1);
      args[n + 1] = store[n];
      ++n;
      continue;
    }
    memcpy(mascot_net_x0, x0, sizeof x0);
    memcpy(mascot_net_p, p, sizeof p);
    mascot_sim_signals = MASCOT_SIG_W | MASCOT_SIG_U;
#if defined(_OPENMP)
    mascot_sim_threads = 1;
#endif
    mascot_dp_evals = 0;
    memset(&mascot_ros_last, 0, sizeof mascot_ros_last);
    mascot_sim_bad_component = -1;
    rc = mascot_sim_main(n + 1, args);
    printf("run %d %d\n", ++k, rc);
    fflush(stdout);
    n = 0;
    if (mascot_sim_stop) { fclose(f); return 130; }
  }
  rc = ferror(f) || !feof(f) || n != 0 ? 2 : 0;
  if (n != 0) fprintf(stderr, "%s: the last run is not ended by an empty line\n", path);
  fclose(f);
  return rc;
}

int main(int argc, char** argv) {
  if (argc == 3 && strcmp(argv[1], "--batch") == 0) return mascot_sim_batch(argv[0], argv[2]);
  return mascot_sim_main(argc, argv);
}
#endif /* MASCOT_SIM_LIBRARY */
