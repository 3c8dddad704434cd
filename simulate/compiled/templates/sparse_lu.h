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

