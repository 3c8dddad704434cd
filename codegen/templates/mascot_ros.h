/* mascot_ros.h: adaptive Rosenbrock (linearly implicit) methods for mascot_sim.c (included there).
 *
 * One step from (t0, y0) with the exact Jacobian J = df/dw (t0, y0) and f_t = df/dt (t0, y0), in the
 * transformed form of Hairer, Wanner, Solving ODE II (2nd ed., 1996), Sec. IV.7, eq. (7.25):
 *   (I / (h gamma) - J) u_i = f(t0 + alpha_i h, y0 + sum_{j<i} a_ij u_j) + sum_{j<i} (c_ij / h) u_j + gamma_i h f_t,
 *   y1 = y0 + sum_i m_i u_i,   error estimate = sum_i e_i u_i (the step minus its embedded solution).
 * A method published in the standard form (alpha_ij, gamma_ij, b, bhat) is converted once at start-up:
 * with Gamma = (gamma_ij) (lower triangular, diagonal gamma), a = (alpha_ij) Gamma^-1,
 * c = diag(1/gamma) - Gamma^-1, m = b Gamma^-1, e = (b - bhat) Gamma^-1, alpha_i = sum_j alpha_ij,
 * gamma_i = sum_j gamma_ij. The tableaux (sources at each; rodas5p is mascot's method, the others are the
 * candidates it was chosen against, docs/codegen.md): rodas5p 5(4), rodas4p2 4(3), rodas4 4(3), ros34pw2 3(2).
 * Error control, step control and initial step are those of mascot_dopri.h (scipy's): RMS norm of
 * error / (atol + rtol max(|y0|, |y1|)), accept when < 1, new step h min(10, 0.9 err^(-1/q)) (at most h
 * after a rejection), on rejection h max(0.2, 0.9 err^(-1/q)), q = the embedded order + 1; scipy's
 * select_initial_step with that order (mascot_dp_select_step of mascot_dopri.h). The output samples come from each method's own continuous extension
 * (built from the stages u_i, so it stays accurate in stiff components, unlike a Hermite interpolant from f).
 *
 * The linear systems: J is assembled over a fixed sparsity pattern from the generated per-agent blocks
 * (mascot_net_agents[i].jac, mascot.codegen.jacobian) and the neighbour table; the pattern is ordered once
 * by minimum degree on the graph of J + J^T, factorised symbolically once (no pivoting: the fill of the
 * elimination is computed exactly, row by row), and every step factorises I / (h gamma) - J numerically
 * on it (row-oriented Gaussian elimination with diagonal pivots) and solves with it s times. Diagonal
 * pivots: measured backward errors below 5e-14 on the paper example for h gamma from 2.5e-9 to 6 s
 * (docs/codegen.md); a zero or non-finite pivot rejects the step (h / 4) instead.
 * With MASCOT_SIM_LIBRARY (the closed-loop FMU) this file is not included; defining MASCOT_SIM_ROS as well
 * includes everything but mascot_ros_run (no file output), for tests.
 */
#define MASCOT_ROS_SMAX 8
#define MASCOT_ROS_HMAX 3

/* A method as published. transformed = 1 (Rodas family, HW (7.25) variables): A = a_ij, G = c_ij, b = m,
 * bh = e, alpha, gi given; the dense output y(t0 + th h) = (1 - th) y0 + th (y1 + (1 - th)(d_1 + th (d_2 +
 * th d_3))), d_r = sum_j H_rj u_j (Hairer-Wanner's rodas.f; Steinebach). transformed = 0 (standard form,
 * PETSc's layout): A = alpha_ij, G = gamma_ij (i > j), b, bh; the dense output y0 + sum_r th^(r+1) sum_j H_rj k_j
 * in the standard stages k = Gamma^-1 u (PETSc's binterpt, transposed). */
typedef struct {
  const char* name;
  int s, q, transformed, nh; /* stages; q = embedded order + 1; dense-output rows */
  double gamma;
  double A[MASCOT_ROS_SMAX][MASCOT_ROS_SMAX], G[MASCOT_ROS_SMAX][MASCOT_ROS_SMAX];
  double b[MASCOT_ROS_SMAX], bh[MASCOT_ROS_SMAX], alpha[MASCOT_ROS_SMAX], gi[MASCOT_ROS_SMAX];
  double H[MASCOT_ROS_HMAX][MASCOT_ROS_SMAX];
} mascot_ros_tableau;

/* Rodas5P (Steinebach, "Construction of Rosenbrock-Wanner method Rodas5P and numerical benchmarks within the
 * Julia Differential Equations package", BIT Numer. Math. 63 (2023) 27): order 5(4), 8 stages, stiffly
 * accurate (stage 7 = stage 6 + u_6, stage 8 = stage 7 + u_7, y1 = stage 8 + u_8, error u_8), dense output of
 * order 4; the numbers as in OrdinaryDiffEq.jl's Rodas5PTableau. */
#define MASCOT_ROS_R5P_A6 -7.502846399306121, 2.561846144803919, -11.627539656261098, -0.18268767659942256, \
                          0.030198172008377946
static const mascot_ros_tableau mascot_ros_tableaux[] = {
  {"rodas5p", 8, 5, 1, 3, 0.21193756319429014,
   {{0},
    {3.0},
    {2.849394379747939, 0.45842242204463923},
    {-6.954028509809101, 2.489845061869568, -10.358996098473584},
    {2.8029986275628964, 0.5072464736228206, -0.3988312541770524, -0.04721187230404641},
    {MASCOT_ROS_R5P_A6},
    {MASCOT_ROS_R5P_A6, 1},
    {MASCOT_ROS_R5P_A6, 1, 1}},
   {{0},
    {-14.155112264123755},
    {-17.97296035885952, -2.859693295451294},
    {147.12150275711716, -1.41221402718213, 71.68940251302358},
    {165.43517024871676, -0.4592823456491126, 42.90938336958603, -5.961986721573306},
    {24.854864614690072, -3.0009227002832186, 47.4931110020768, 5.5814197821558125, -0.6610691825249471},
    {30.91273214028599, -3.1208243349937974, 77.79954646070892, 34.28646028294783, -19.097331116725623,
     -28.087943162872662},
    {37.80277123390563, -3.2571969029072276, 112.26918849496327, 66.9347231244047, -40.06618937091002,
     -54.66780262877968, -9.48861652309627}},
   {MASCOT_ROS_R5P_A6, 1, 1, 1},
   {0, 0, 0, 0, 0, 0, 0, 1},
   {0, 0.6358126895828704, 0.4095798393397535, 0.9769306725060716, 0.4288403609558664, 1, 1, 1},
   {0.21193756319429014, -0.42387512638858027, -0.3384627126235924, 1.8046452872882734, 2.325825639765069},
   {{25.948786856663858, -2.5579724845846235, 10.433815404888879, -2.3679251022685204, 0.524948541321073,
     1.1241088310450404, 0.4272876194431874, -0.17202221070155493},
    {-9.91568850695171, -0.9689944594115154, 3.0438037242978453, -24.495224566215796, 20.176138334709044,
     15.98066361424651, -6.789040303419874, -6.710236069923372},
    {11.419903575922262, 2.8879645146136994, 72.92137995996029, 80.12511834622643, -52.072871366152654,
     -59.78993625266729, -0.15582684282751913, 4.883087185713722}}},
  /* Rodas4P2 (Steinebach, "Improvement of Rosenbrock-Wanner method RODASP", in Progress in Differential-
   * Algebraic Equations II, Springer 2020, 165-184): order 4(3), 6 stages, stiffly accurate, Prothero-Robinson
   * conditions, dense output of order 3; the numbers as in OrdinaryDiffEq.jl (RODAS4P2A, C, c, d, H). */
  {"rodas4p2", 6, 4, 1, 2, 0.25,
   {{0},
    {3},
    {0.906377755268814, -0.189707390391685},
    {3.758617027739064, 1.161741776019525, -0.849258085312803},
    {7.089566927282776, 4.573591406461604, -8.423496976860259, -0.959280113459775},
    {7.089566927282776, 4.573591406461604, -8.423496976860259, -0.959280113459775, 1}},
   {{0},
    {-12},
    {-6.354581592719008, 0.338972550544623},
    {-8.575016317114033, -7.606483992117508, 12.22499765012482},
    {-5.888975457523102, -8.157396617841821, 24.805546872612922, 12.790401512796979},
    {-4.408651676063871, -6.692003137674639, 24.625568527593117, 16.627521966636085, -5.714285714285718}},
   {7.089566927282776, 4.573591406461604, -8.423496976860259, -0.959280113459775, 1, 1},
   {0, 0, 0, 0, 0, 1},
   {0, 0.75, 0.321448134013046, 0.519745732277726, 1, 1},
   {0.25, -0.5, -0.189532918363016, 0.085612108792769, 0, 0},
   {{-5.323528268423303, -10.042123754867493, 17.175254928256965, -5.079931171878093, -0.016185991706112},
    {6.984505741529879, 6.914061169603662, -0.849178943070653, 18.104410789349338, -3.516963011559032}}},
  /* RODAS (Hairer, Wanner, Solving ODE II, Sec. VI.4 / rodas.f, METH = 1): order 4(3), 6 stages, stiffly
   * accurate, dense output of order 3 (rodas.f's coefficients). */
  {"rodas4", 6, 4, 1, 2, 0.25,
   {{0},
    {1.544},
    {0.9466785280815826, 0.2557011698983284},
    {3.314825187068521, 2.896124015972201, 0.9986419139977817},
    {1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950},
    {1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 1.0}},
   {{0},
    {-5.6688},
    {-2.430093356833875, -0.2063599157091915},
    {-0.1073529058151375, -9.594562251023355, -20.47028614809616},
    {7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160},
    {8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136, -6.058818238834054}},
   {1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 1, 1},
   {0, 0, 0, 0, 0, 1},
   {0, 0.386, 0.21, 0.63, 1, 1},
   {0.25, -0.1043, 0.1035, -0.3620000000000023e-01, 0, 0},
   {{10.12623508344586, -7.487995877610167, -34.80091861555747, -7.992771707568823, 1.025137723295662},
    {-0.6762803392801253, 6.087714651680015, 16.43084320892478, 24.76722511418386, -6.594389125716872}}},
  /* ROS34PW2 (Rang, Angermann, "New Rosenbrock W-methods of order 3 for partial differential algebraic
   * equations of index 1", BIT 45 (2005) 761-787): order 3(2), 4 stages, L-stable, a W-method; standard form
   * and dense output of order 3 as in PETSc's TSROSWRA34PW2. */
  {"ros34pw2", 4, 3, 0, 3, 4.3586652150845900e-01,
   {{0},
    {8.7173304301691801e-01},
    {8.4457060015369423e-01, -1.1299064236484185e-01},
    {0, 0, 1}},
   {{0},
    {-8.7173304301691801e-01},
    {-9.0338057013044082e-01, 5.4180672388095326e-02},
    {2.4212380706095346e-01, -1.2232505839045147e+00, 5.4526025533510214e-01}},
   {2.4212380706095346e-01, -1.2232505839045147e+00, 1.5452602553351020e+00, 4.3586652150845900e-01},
   {3.7810903145819369e-01, -9.6042292212423178e-02, 5.0000000000000000e-01, 2.1793326075422950e-01},
   {0}, {0},
   {{1.0564298455794094, 2.296429974281067, -1.307599564525376, -1.045260255335102},
    {-1.3864882699759573, -8.262611700275677, 7.250979895056055, 2.398120075195581},
    {0.5721822314575016, 4.742931142090097, -4.398120075195578, -0.9169932983520199}}},
};
#undef MASCOT_ROS_R5P_A6
#define MASCOT_ROS_METHODS ((int)(sizeof mascot_ros_tableaux / sizeof mascot_ros_tableaux[0]))

/* the transformed coefficients of one method; dense output (rodas, 1) or polynomial (0) with d_r = sum H_ri u_i */
typedef struct {
  int s, q, rodas_dense, nh;
  double gamma, a[MASCOT_ROS_SMAX][MASCOT_ROS_SMAX], c[MASCOT_ROS_SMAX][MASCOT_ROS_SMAX];
  double m[MASCOT_ROS_SMAX], e[MASCOT_ROS_SMAX], alpha[MASCOT_ROS_SMAX], gi[MASCOT_ROS_SMAX];
  double H[MASCOT_ROS_HMAX][MASCOT_ROS_SMAX];
} mascot_ros_coef;

/* the method called name, transformed into co; 0 when known */
static int mascot_ros_method(const char* name, mascot_ros_coef* co) {
  const mascot_ros_tableau* tb = NULL;
  double Gm[MASCOT_ROS_SMAX][MASCOT_ROS_SMAX], Gi[MASCOT_ROS_SMAX][MASCOT_ROS_SMAX];
  int i, j, l, r, s;
  for (i = 0; i < MASCOT_ROS_METHODS; ++i)
    if (strcmp(mascot_ros_tableaux[i].name, name) == 0) tb = &mascot_ros_tableaux[i];
  if (!tb) return 1;
  memset(co, 0, sizeof *co);
  co->s = s = tb->s;
  co->q = tb->q;
  co->nh = tb->nh;
  co->gamma = tb->gamma;
  co->rodas_dense = tb->transformed;
  if (tb->transformed) {
    memcpy(co->a, tb->A, sizeof co->a);
    memcpy(co->c, tb->G, sizeof co->c);
    memcpy(co->m, tb->b, sizeof co->m);
    memcpy(co->e, tb->bh, sizeof co->e);
    memcpy(co->alpha, tb->alpha, sizeof co->alpha);
    memcpy(co->gi, tb->gi, sizeof co->gi);
    memcpy(co->H, tb->H, sizeof co->H);
    return 0;
  }
  for (i = 0; i < s; ++i)
    for (j = 0; j < s; ++j) Gm[i][j] = j < i ? tb->G[i][j] : (i == j ? tb->gamma : 0);
  for (j = 0; j < s; ++j) /* Gi = Gm^-1, column by column (forward substitution) */
    for (i = 0; i < s; ++i) {
      double v = i == j ? 1 : 0;
      for (l = 0; l < i; ++l) v -= Gm[i][l] * Gi[l][j];
      Gi[i][j] = v / Gm[i][i];
    }
  for (i = 0; i < s; ++i) {
    for (j = 0; j < s; ++j) {
      double a = 0;
      for (l = 0; l < s; ++l) a += tb->A[i][l] * Gi[l][j];
      if (j < i) { co->a[i][j] = a; co->c[i][j] = -Gi[i][j]; }
      co->m[j] += tb->b[i] * Gi[i][j];
      co->e[j] += (tb->b[i] - tb->bh[i]) * Gi[i][j];
      for (r = 0; r < tb->nh; ++r) co->H[r][j] += tb->H[r][i] * Gi[i][j];
    }
    for (j = 0; j < s; ++j) { co->alpha[i] += tb->A[i][j]; co->gi[i] += Gm[i][j]; }
  }
  return 0;
}

/* ---- the sparse Jacobian and its LU factors (allocated once per run) ---- */
typedef struct {
  int n, nnz, fnnz;
  int *jp, *jj;            /* J: CSR over the rows of w (sorted columns, every diagonal entry present) */
  double* jv;
  int *amap, *aoff;        /* agent i's generated nonzeros aoff[i] .. aoff[i+1]-1 -> positions in jv */
  double *jloc, *ft;       /* one agent's nonzeros; f_t (n) */
  int *perm, *iperm;       /* pivot k is row/column perm[k] of J; iperm its inverse */
  int *fp, *fj, *fdiag;    /* F = L + U in the pivot order: CSR, sorted columns, diagonal positions */
  double *fv, *x;          /* F's values; a dense work row (n) */
  int* jpos;               /* J's nonzero q -> its position in F */
} mascot_ros_sys;

static void mascot_ros_free(mascot_ros_sys* S) {
  free(S->jp); free(S->jj); free(S->jv); free(S->amap); free(S->aoff); free(S->jloc);
  free(S->ft); free(S->perm); free(S->iperm); free(S->fp); free(S->fj); free(S->fdiag); free(S->fv); free(S->x);
  free(S->jpos);
  memset(S, 0, sizeof *S);
}

/* a growable int array */
typedef struct { int *v, n, cap; } mascot_ros_ivec;

static int mascot_ros_push(mascot_ros_ivec* a, int x) {
  if (a->n == a->cap) {
    int cap = a->cap ? 2 * a->cap : 8;
    int* v = (int*)realloc(a->v, (size_t)cap * sizeof(int));
    if (!v) return 1;
    a->v = v;
    a->cap = cap;
  }
  a->v[a->n++] = x;
  return 0;
}

/* global column of agent i's local Jacobian column c (columns [x_i; xi_i; y_j ...]) */
static int mascot_ros_column(int i, int c) {
  const mascot_net_agent* a = &mascot_net_agents[i];
  int own = MASCOT_NET_NX + a->nxi, e;
  if (c < own) return a->x_off + c;
  e = (c - own) / MASCOT_NET_M;
  return mascot_net_agents[mascot_net_col[mascot_net_row_ptr[i] + e]].x_off + (c - own) % MASCOT_NET_M;
}

/* minimum degree on the graph of J + J^T (explicit elimination graph, a heap of (degree, node) with stale
 * entries skipped; ties broken by the node's index): S->perm and S->iperm */
static int mascot_ros_order(mascot_ros_sys* S) {
  int n = S->n, i, q, r, v, bad = 0, hn = 0, hcap = 0;
  mascot_ros_ivec* adj = (mascot_ros_ivec*)calloc((size_t)n, sizeof(mascot_ros_ivec));
  int* mark = (int*)malloc((size_t)n * sizeof(int));
  char* done = (char*)calloc((size_t)n, 1);
  long long* heap = NULL; /* degree * 2^32 + node */
  if (!adj || !mark || !done) bad = 1;
  for (i = 0; i < n && !bad; ++i) mark[i] = -1;
  for (i = 0; i < n && !bad; ++i) { /* adjacency without duplicates: mark[j] = i while building row i */
    for (q = S->jp[i]; q < S->jp[i + 1] && !bad; ++q) {
      int j = S->jj[q];
      if (j == i) continue;
      bad |= mascot_ros_push(&adj[i], j) | mascot_ros_push(&adj[j], i);
    }
  }
  for (i = 0; i < n && !bad; ++i) { /* remove duplicates */
    int k = 0;
    for (q = 0; q < adj[i].n; ++q)
      if (mark[adj[i].v[q]] != i) { mark[adj[i].v[q]] = i; adj[i].v[k++] = adj[i].v[q]; }
    adj[i].n = k;
  }
  for (i = 0; i < n; ++i) mark[i] = -1;
#define MASCOT_ROS_HEAP_PUSH(key)                                                                         \
  do {                                                                                                    \
    long long kk_ = (key);                                                                                \
    int c_ = hn++, p_;                                                                                    \
    if (hn > hcap) {                                                                                      \
      long long* h_ = (long long*)realloc(heap, (size_t)(hcap = 2 * hn + 16) * sizeof(long long));        \
      if (!h_) { bad = 1; break; }                                                                        \
      heap = h_;                                                                                          \
    }                                                                                                     \
    while (c_ > 0 && heap[p_ = (c_ - 1) / 2] > kk_) { heap[c_] = heap[p_]; c_ = p_; }                     \
    heap[c_] = kk_;                                                                                       \
  } while (0)
  for (i = 0; i < n && !bad; ++i) MASCOT_ROS_HEAP_PUSH(((long long)adj[i].n << 32) | i);
  for (r = 0; r < n && !bad;) {
    long long top, last;
    int c, ch;
    if (hn == 0) { bad = 1; break; }
    top = heap[0];
    last = heap[--hn];
    for (c = 0; (ch = 2 * c + 1) < hn; c = ch) { /* sift down */
      if (ch + 1 < hn && heap[ch + 1] < heap[ch]) ++ch;
      if (heap[ch] >= last) break;
      heap[c] = heap[ch];
    }
    if (hn > 0) heap[c] = last;
    v = (int)(top & 0xffffffffLL);
    if (done[v] || (int)(top >> 32) != adj[v].n) continue;
    done[v] = 1;
    S->perm[r++] = v;
    for (q = 0; q < adj[v].n && !bad; ++q) { /* the neighbours of v become a clique, v leaves the graph */
      int u = adj[v].v[q], k = 0, p;
      for (p = 0; p < adj[u].n; ++p)
        if (adj[u].v[p] != v) { mark[adj[u].v[p]] = -2 - u; adj[u].v[k++] = adj[u].v[p]; }
      adj[u].n = k;
      for (p = 0; p < adj[v].n && !bad; ++p) {
        int x = adj[v].v[p];
        if (x != u && mark[x] != -2 - u) bad |= mascot_ros_push(&adj[u], x);
      }
      if (!bad) MASCOT_ROS_HEAP_PUSH(((long long)adj[u].n << 32) | u);
    }
    adj[v].n = 0;
  }
#undef MASCOT_ROS_HEAP_PUSH
  for (i = 0; i < n && !bad; ++i) S->iperm[S->perm[i]] = i;
  if (adj)
    for (i = 0; i < n; ++i) free(adj[i].v);
  free(adj); free(mark); free(done); free(heap);
  return bad;
}

/* the exact fill of Gaussian elimination without pivoting in the order perm: F's pattern, row by row
 * (row i = row i of the permuted J, merged with the U part of every row k < i it reaches, in increasing k),
 * and the position of every J nonzero in F */
static int mascot_ros_symbolic(mascot_ros_sys* S) {
  int n = S->n, i, q, bad = 0;
  int* next = (int*)malloc((size_t)(n + 1) * sizeof(int)); /* the row's sorted column list; n ends it */
  int* mark = (int*)malloc((size_t)n * sizeof(int));
  mascot_ros_ivec fj = {NULL, 0, 0};
  S->fp = (int*)malloc((size_t)(n + 1) * sizeof(int));
  S->fdiag = (int*)malloc((size_t)n * sizeof(int));
  if (!next || !mark || !S->fp || !S->fdiag) bad = 1;
  for (i = 0; i < n && !bad; ++i) mark[i] = -1;
  if (!bad) S->fp[0] = 0;
  for (i = 0; i < n && !bad; ++i) {
    int r = S->perm[i], head = n, k, prev;
    for (q = S->jp[r]; q < S->jp[r + 1]; ++q) { /* insert the permuted columns, sorted */
      int j = S->iperm[S->jj[q]], *at = &head;
      while (*at < j) at = &next[*at];
      next[j] = *at;
      *at = j;
      mark[j] = i;
    }
    for (k = head; k < i; k = next[k]) { /* merge the U part of row k (columns > k) */
      int e;
      prev = k;
      for (e = S->fdiag[k] + 1; e < S->fp[k + 1]; ++e) {
        int j = fj.v[e];
        if (mark[j] == i) continue;
        while (next[prev] < j) prev = next[prev];
        next[j] = next[prev];
        next[prev] = j;
        mark[j] = i;
        prev = j;
      }
    }
    for (k = head; k < n && !bad; k = next[k]) {
      if (k == i) S->fdiag[i] = fj.n;
      bad |= mascot_ros_push(&fj, k);
    }
    S->fp[i + 1] = fj.n;
  }
  S->fj = fj.v;
  S->fnnz = fj.n;
  S->fv = bad ? NULL : (double*)malloc((size_t)(fj.n > 0 ? fj.n : 1) * sizeof(double));
  S->jpos = bad ? NULL : (int*)malloc((size_t)(S->nnz > 0 ? S->nnz : 1) * sizeof(int));
  if (!S->fv || !S->jpos) bad = 1;
  for (i = 0; i < n && !bad; ++i) { /* J's row r holds pivot row iperm[r] */
    int row = S->iperm[i];
    for (q = S->jp[i]; q < S->jp[i + 1]; ++q) {
      int j = S->iperm[S->jj[q]], lo = S->fp[row], hi = S->fp[row + 1] - 1;
      while (lo < hi) { int mid = (lo + hi) / 2; if (S->fj[mid] < j) lo = mid + 1; else hi = mid; }
      S->jpos[q] = lo;
    }
  }
  free(next); free(mark);
  return bad;
}

/* the pattern of J from the generated blocks, the ordering and the symbolic factorisation; 0 on success */
static int mascot_ros_setup(mascot_ros_sys* S) {
  int n = NW, i, c, q, g = 0, maxloc = 1, bad = 0, *cnt, *rowof;
  memset(S, 0, sizeof *S);
  S->n = n;
  S->aoff = (int*)malloc((size_t)(MASCOT_NET_N + 1) * sizeof(int));
  if (!S->aoff) return 1;
  S->aoff[0] = 0;
  for (i = 0; i < MASCOT_NET_N; ++i) {
    const casadi_int* sp = mascot_net_agents[i].jac_sparsity(0);
    int nz = (int)sp[2 + sp[1]];
    S->aoff[i + 1] = S->aoff[i] + nz;
    if (nz > maxloc) maxloc = nz;
  }
  S->jp = (int*)calloc((size_t)(n + 1), sizeof(int));
  cnt = (int*)calloc((size_t)n, sizeof(int));
  rowof = (int*)malloc((size_t)(S->aoff[MASCOT_NET_N] > 0 ? S->aoff[MASCOT_NET_N] : 1) * sizeof(int));
  S->amap = (int*)malloc((size_t)(S->aoff[MASCOT_NET_N] > 0 ? S->aoff[MASCOT_NET_N] : 1) * sizeof(int));
  S->jloc = (double*)malloc((size_t)maxloc * sizeof(double));
  S->ft = (double*)calloc((size_t)n, sizeof(double));
  S->x = (double*)calloc((size_t)n, sizeof(double));
  S->perm = (int*)malloc((size_t)n * sizeof(int));
  S->iperm = (int*)malloc((size_t)n * sizeof(int));
  if (!S->jp || !cnt || !rowof || !S->amap || !S->jloc || !S->ft || !S->x || !S->perm || !S->iperm) {
    free(cnt); free(rowof);
    return 1;
  }
  for (i = 0; i < MASCOT_NET_N; ++i) { /* count per row, the diagonal included once */
    const casadi_int* sp = mascot_net_agents[i].jac_sparsity(0);
    int ncol = (int)sp[1];
    const casadi_int *colind = sp + 2, *row = sp + 3 + ncol;
    for (c = 0; c < ncol; ++c)
      for (q = (int)colind[c]; q < (int)colind[c + 1]; ++q, ++g) {
        int R = mascot_net_agents[i].x_off + (int)row[q];
        rowof[g] = R;
        if (mascot_ros_column(i, c) != R) cnt[R]++;
      }
  }
  for (i = 0; i < n; ++i) S->jp[i + 1] = S->jp[i] + cnt[i] + 1;
  S->nnz = S->jp[n];
  S->jj = (int*)malloc((size_t)S->nnz * sizeof(int));
  S->jv = (double*)calloc((size_t)S->nnz, sizeof(double));
  if (!S->jj || !S->jv) { free(cnt); free(rowof); return 1; }
  for (i = 0; i < n; ++i) { S->jj[S->jp[i]] = i; cnt[i] = 1; } /* the diagonal, then the rest of the row */
  g = 0;
  for (i = 0; i < MASCOT_NET_N; ++i) {
    const casadi_int* sp = mascot_net_agents[i].jac_sparsity(0);
    int ncol = (int)sp[1];
    const casadi_int* colind = sp + 2;
    for (c = 0; c < ncol; ++c)
      for (q = (int)colind[c]; q < (int)colind[c + 1]; ++q, ++g) {
        int R = rowof[g], C = mascot_ros_column(i, c);
        if (C != R) S->jj[S->jp[R] + cnt[R]++] = C;
      }
  }
  for (i = 0; i < n; ++i) { /* sort each row (insertion sort: rows are short) */
    int lo = S->jp[i], hi = S->jp[i + 1], a, b;
    for (a = lo + 1; a < hi; ++a)
      for (b = a; b > lo && S->jj[b - 1] > S->jj[b]; --b) {
        int t = S->jj[b];
        S->jj[b] = S->jj[b - 1];
        S->jj[b - 1] = t;
      }
  }
  /* every generated nonzero's place in the sorted rows */
  g = 0;
  for (i = 0; i < MASCOT_NET_N; ++i) {
    const casadi_int* sp = mascot_net_agents[i].jac_sparsity(0);
    int ncol = (int)sp[1];
    const casadi_int* colind = sp + 2;
    for (c = 0; c < ncol; ++c)
      for (q = (int)colind[c]; q < (int)colind[c + 1]; ++q, ++g) {
        int R = rowof[g], C = mascot_ros_column(i, c), a;
        for (a = S->jp[R]; S->jj[a] != C; ++a) {}
        S->amap[g] = a;
      }
  }
  free(cnt); free(rowof);
  bad = mascot_ros_order(S);
  if (!bad) bad = mascot_ros_symbolic(S);
  return bad;
}

/* J and f_t at (t, w) into S->jv, S->ft */
static int mascot_ros_jacobian(casadi_real t, const casadi_real* w, mascot_ros_sys* S, mascot_sim_work* k) {
  casadi_real ydot[MASCOT_NET_M];
  int i, q;
  if (mascot_sim_leader(t, k)) return 1;
  k->arg[0] = &t;
  k->res[0] = ydot;
  if (MASCOT_NET_LEADER_DOT(k->arg, k->res, k->iw, k->w, 0)) return 1;
  for (i = 0; i < MASCOT_NET_N; ++i) {
    const mascot_net_agent* a = &mascot_net_agents[i];
    const int* map = S->amap + S->aoff[i];
    mascot_sim_gather(i, w, k);
    k->arg[0] = &t;
    k->arg[1] = w + a->x_off;
    k->arg[2] = w + a->xi_off;
    k->arg[3] = k->xn;
    k->arg[4] = k->yd;
    k->arg[5] = ydot;
    k->arg[6] = k->p + a->p_off;
    k->res[0] = S->jloc;
    k->res[1] = S->ft + a->x_off;
    if (a->jac(k->arg, k->res, k->iw, k->w, 0)) return 1;
    for (q = 0; q < S->aoff[i + 1] - S->aoff[i]; ++q) S->jv[map[q]] = S->jloc[q];
  }
  return 0;
}

/* F = LU of I / hg - J (hg = h gamma); 1 on a zero or non-finite pivot */
static int mascot_ros_factor(double hg, mascot_ros_sys* S) {
  int n = S->n, i, q, e;
  double* x = S->x;
  for (q = 0; q < S->fnnz; ++q) S->fv[q] = 0;
  for (q = 0; q < S->nnz; ++q) S->fv[S->jpos[q]] = -S->jv[q];
  for (i = 0; i < n; ++i) S->fv[S->fdiag[i]] += 1 / hg;
  for (i = 0; i < n; ++i) {
    int lo = S->fp[i], hi = S->fp[i + 1], d = S->fdiag[i];
    for (q = lo; q < hi; ++q) x[S->fj[q]] = S->fv[q];
    for (q = lo; q < d; ++q) {
      int k = S->fj[q];
      double l = x[k] / S->fv[S->fdiag[k]];
      x[k] = l;
      if (l != 0)
        for (e = S->fdiag[k] + 1; e < S->fp[k + 1]; ++e) x[S->fj[e]] -= l * S->fv[e];
    }
    for (q = lo; q < hi; ++q) S->fv[q] = x[S->fj[q]];
    if (!(fabs(S->fv[d]) > 0) || !isfinite(S->fv[d])) return 1;
  }
  return 0;
}

/* b := (I / hg - J)^-1 b with the factors of mascot_ros_factor; y is a work vector (n) */
static void mascot_ros_solve(const mascot_ros_sys* S, casadi_real* b, casadi_real* y) {
  const int n = S->n, *fp = S->fp, *fj = S->fj, *fdiag = S->fdiag, *perm = S->perm;
  const double* fv = S->fv;
  int i, q;
  for (i = 0; i < n; ++i) {
    double v = b[perm[i]];
    for (q = fp[i]; q < fdiag[i]; ++q) v -= fv[q] * y[fj[q]];
    y[i] = v;
  }
  for (i = n - 1; i >= 0; --i) {
    double v = y[i];
    for (q = fdiag[i] + 1; q < fp[i + 1]; ++q) v -= fv[q] * y[fj[q]];
    y[i] = v / fv[fdiag[i]];
  }
  for (i = 0; i < n; ++i) b[perm[i]] = y[i];
}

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

#ifndef MASCOT_SIM_LIBRARY
static mascot_ros_counts mascot_ros_last; /* the counts of the last run (reported on exit) */
static long mascot_ros_lu_nnz = 0, mascot_ros_j_nnz = 0;

/* the whole run: samples s = 1..samples at s * dt; returns the status of mascot_sim.c (3 also when out of memory) */
static int mascot_ros_run(FILE* f, mascot_sim_header* hd, casadi_real* w, double dt, long samples, double rtol,
                          double atol, double limit, long progress, const mascot_ros_coef* co, mascot_sim_work* k) {
  static mascot_ros_work d;
  static casadi_real out[NW];
  static mascot_ros_sys S;
  mascot_ros_counts* n = &mascot_ros_last;
  double t = 0, h, done, t_end = (double)samples * dt;
  long s = 1, j;
  int status = 0;
  if (mascot_ros_setup(&S)) {
    fprintf(stderr, "mascot_sim: out of memory for the sparse Jacobian\n");
    mascot_ros_free(&S);
    return 3;
  }
  mascot_ros_j_nnz = S.nnz;
  mascot_ros_lu_nnz = S.fnnz;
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
    for (; s <= samples && (double)s * dt <= (t + done) * (1 + 1e-12); ++s) {
      double ts = (double)s * dt;
      if (ts >= t + done) for (j = 0; j < NW; ++j) out[j] = d.ynew[j];
      else mascot_ros_dense(w, (ts - t) / done, co, &d, out);
      if ((status = mascot_sim_record(f, ts, out, k))) break;
      hd->samples++;
      if (mascot_sim_bad(out, limit)) { status = 1; break; }
      if (progress > 0 && s % progress == 0) { printf("t %.17g\n", ts); fflush(stdout); }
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
