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
 * (mascot_net_agents[i].jac, mascot.simulate.compiled.jacobian_blocks) and the neighbour table; the pattern is ordered once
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

