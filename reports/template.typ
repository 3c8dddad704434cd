// mascot stability report. Data come from data.json (reports/context.py); figures are
// PNG files beside it. Math strings in the data are produced by reports/mathfmt.py.
#let data = json("data.json")
#let meta = data.meta
#let chk = data.check
#let lem = chk.lemma4
#let m(s) = eval(s, mode: "math")
#let ok(flag) = if flag { text(fill: rgb("#1a7f37"))[pass] } else { text(fill: rgb("#cf222e"), weight: "bold")[FAIL] }
#let fig(name, caption, width: 100%) = if name in data.figures {
  figure(image(data.figures.at(name), width: width), caption: caption)
}

#set document(title: "Stability report: " + meta.name, author: "mascot")
#set page(paper: "a4", margin: (x: 2cm, y: 2.2cm), numbering: "1",
  header: context { if counter(page).get().first() > 1 [#set text(8pt, fill: gray); mascot stability report · #meta.name #h(1fr) #meta.sha256.slice(0, 12)] })
#set text(font: "Libertinus Serif", size: 10pt, lang: "en")
#set par(justify: true)
#set heading(numbering: "1.")
#set math.mat(delim: "[")
#show raw: set text(font: "DejaVu Sans Mono", size: 8.5pt)
#set table(stroke: 0.4pt + gray, inset: 4pt)
#show table: set text(size: 8.5pt)

// ---------------------------------------------------------------- 1. title page
#align(center)[
  #v(3cm)
  #text(22pt, weight: "bold")[Stability report]
  #v(0.3cm)
  #text(15pt)[#meta.name]
  #v(0.8cm)
  #text(10pt)[Distributed adaptive NN / HODO consensus control \ after Jin, Chen, Sun, Wang, _IEEE Access_ 11 (2023) 104393–104404]
  #v(1cm)
]
#block(fill: luma(245), inset: 10pt, radius: 3pt, width: 100%)[
  *Verdict.* #meta.verdict
  #if data.simulation != none [ #data.simulation.summary ]
]
#v(0.5cm)
#table(columns: (auto, 1fr),
  [design], [#meta.name],
  [source], [#raw(meta.source)],
  [SHA-256 of the design file], [#raw(meta.sha256)],
  [date], [#meta.date],
  [produced by], [#meta.versions.map(v => v.name + " " + v.version).join(", ")],
)
#pagebreak()
#outline(depth: 1)

// ---------------------------------------------------------------- 2. the system
= The system
#let sys = data.system
#sys.N agents, each of order $n = #sys.n$ with $m = #sys.m$ outputs and $s = #sys.s$ inputs
(model #raw(sys.model)), in the strict-feedback form (1):
$ dot(x)_i^q = F_i^q (overline(x)_i^q) + G_i^q (overline(x)_i^q) x_i^(q+1) + Delta f_i^q + d_i^q, quad
  dot(x)_i^n = F_i^n + G_i^n u_i + Delta f_i^n + d_i^n, quad y_i = x_i^1 . $
Here $x_(q,j)$ denotes component $j$ (from 0) of $x^q$.
#for e in sys.equations [
  $ F^#e.q = #m(e.F), quad G^#e.q = #m(e.G) $
]
The leader's output is $y^d (t) = #m(sys.leader)$.

#if sys.parameters.len() > 0 [
  #table(columns: 2, [*parameter*], [*value*], ..sys.parameters.map(p => (raw(p.name), p.value)).flatten())
]

*Agents.* Initial states, uncertainties $Delta f_i^q$ and disturbances $d_i^q$:
#table(columns: (auto, auto, 1fr, 1fr),
  [*agent*], [*$x_i (0)$*], [*uncertainty*], [*disturbance*],
  ..sys.agents.map(a => (
    str(a.index), m(a.x0),
    if a.uncertainty.len() == 0 [0] else { a.uncertainty.map(u => m("Delta f^" + str(u.q) + " = " + u.math)).join(linebreak()) },
    if a.disturbance.len() == 0 [0] else { a.disturbance.map(u => m("d^" + str(u.q) + " = " + u.math)).join(linebreak()) },
  )).flatten()
)

#if sys.agents_omitted > 0 [(The table shows the first #sys.agents.len() agents; #sys.agents_omitted more are not printed.)]

*Gains.*
#table(columns: (auto, auto, 1fr, auto, 1fr, 1fr, auto),
  [*agents*], [$k_i$], [$C_i^1, ..., C_i^n$], [$Upsilon_i^q$], [*observer* $k_i^(q ell)$], [*network*], [*a, b, π*],
  ..data.gains.map(g => (g.agents, g.k, m(g.C), m(g.Upsilon), m(g.observer), m(g.network), m(g.analysis))).flatten()
)

#fig("graph", [The communication graph: followers 1…N (blue), the virtual leader 0 (red) and its pinning links $h_i$ (dashed).], width: 45%)

// ---------------------------------------------------------------- 3. Lemma 4
= Lemma 4: the graph
#if lem.L != none [ $ L = #m(lem.L), quad H = #m(lem.H) $ ] else [ ($L$ and $H$ are not printed for #sys.N agents.) ]
$cal(L)(tilde(L)) = (L + H) times.o I_m$ has the eigenvalues #lem.eigs (each $m$ times);
it is positive definite: #ok(lem.pd). $lambda_min = #lem.lambda_min$, $lambda_max = #lem.lambda_max$,
$lambda_max (Delta) = 1 \/ lambda_min = #lem.lmd$ with $Delta = cal(L)(tilde(L))^(-1)$ (28).
The graph has #lem.components connected component(s), each pinned.

The identity (20), $1/2 X^T cal(L)(tilde(L)) X = 1/2 (Z + ϖ)^T Delta (Z + ϖ) = 1/2 (Z + ϖ)^T X$, was verified
*symbolically* (CasADi, $z_i^1$ built from (16) over each agent's neighbours): the difference polynomials
vanish to #lem.residual. #ok(lem.identity)

#if chk.topologies.len() > 1 [
  *Under the design's faults* the graph switches; Lemma 4 for every topology (the first is fault-free).
  Theorem 1 assumes a fixed graph, so the verdict below is for the fault-free one.
  #table(columns: 5, [*from (s)*], [*to (s)*], [*positive definite*], [$lambda_min$], [$lambda_max (Delta)$],
    ..chk.topologies.map(t => (t.start, t.end, ok(t.pd), t.lambda_min, t.lmd)).flatten())
]

// ---------------------------------------------------------------- 4. observers
= Observers: (14) and the Lyapunov equation (15)
#if chk.observers.len() == 0 [The design has no disturbance observer.] else [
  For each agent and observer subsystem, $K_i^q$ is the Jacobian of the observer error dynamics derived
  symbolically from (9)–(12); $P_i^q$ solves $K^T P + P K = -Q$ (scipy), cross-checked with python-control.
  #for o in chk.observers [
    *Agents #o.agents, subsystem $q = #o.q$:* $K = #m(o.K)$

    eigenvalues #o.eig (Hurwitz: #ok(o.hurwitz)); $lambda(P) in [#o.P_min, #o.P_max]$; residual of (15)
    #o.residual; scipy vs python-control #o.backend.
  ]
]

// ---------------------------------------------------------------- 5. Theorem 1
= Theorem 1: the inequalities and κ
Condition C1 of Section III: $lambda_min (C_i^1) >= k_i/2 lambda_max (Delta) + 1/2 (overline(lambda)_i^1 + 1)$.
#table(columns: 6, [*condition*], [*agents*], [*lhs*], [*rhs*], [*margin*], [],
  ..chk.conditions.map(c => (c.name, c.agents, c.lhs, c.rhs, c.margin, ok(c.holds))).flatten())

The terms of $kappa$ in (77), as printed, and beside each the rate that actually follows from the Lyapunov
function (68) (V weighs $z$, $epsilon$, $tilde(W)$ by $1/2$ and $tilde(cal(D))$ by $P$; see the notes below):
#let formula = (
  "k": $k_i$ + " (rigorous: " + $2[lambda_min (C_i^1) - (overline(lambda)_i^1 + 1)\/2] \/ lambda_max (Delta)$ + ")",
  "virtual": $lambda_min (C_i^q) - (overline(lambda)_i^q + 1)\/2$,
  "final": $lambda_min (C_i^n) - 1\/2$,
  "filter": $lambda_min ((Upsilon_i^q)^(-1)) - 1$,
  "observer": $lambda_min (Q_i^q - I\/2 - c P_i^(q T) P_i^q)$,
  "network": $lambda_i^q (1 - 1\/(2 pi_i^q)) - b_i^q sum_ell iota lambda_max (Gamma^(-1) k^(q ell T) k^(q ell) Gamma^(-1))$,
)
#table(columns: (auto, 1fr, auto, auto, auto, auto), align: (left, left, center, right, right, center),
  [*term*], [*formula (printed)*], [*agents, q*], [*printed*], [*rigorous*], [],
  ..chk.terms.map(t => (t.term, formula.at(t.term, default: t.term), t.agents + (if t.q != "" { ", " + t.q } else { "" }),
    t.printed, t.rigorous, ok(t.holds))).flatten())
In the observer term $c = 1\/a + 1\/b$ where the subsystem also carries a network, else $1\/a$.

$kappa = #chk.kappa$ as printed#if chk.binding != none [, bound by the *#chk.binding.term* term of agent #chk.binding.agent#if chk.binding.q != none [ (q = #chk.binding.q)]]; rigorous rate #chk.kappa_rigorous.
Verdict: *#chk.verdict*. Feasible as printed: #ok(chk.feasible); rigorous rate positive: #ok(chk.feasible_rigorous).
#if chk.reasons.len() > 0 [
  #list(..chk.reasons)
]
#if chk.bounds != none [
  With the design's bounds on the unknown constants, $M = #chk.bounds.M$ and the ultimate bounds (79)–(81) are
  $norm(X^1) <= #chk.bounds.X$ (printed form with $lambda_max$: #chk.bounds.X_printed), $norm(z_i^q), norm(tilde(W)_i^q) <= #chk.bounds.z$.
] else [
  The design gives no bounds on the unknown constants of $M$ (`[analysis.bounds]`), so no ultimate bound is stated.
]

*Notes on the proof.* The update laws are $dot(hat(W)) = Gamma^(-1)[Phi dot.o z - lambda hat(W)]$, so the leakage
enters $dot(V)$ as $lambda tilde(W)^T Gamma^(-1) hat(W)$, not $lambda tilde(W)^T hat(W)$ as (74) prints; the rigorous
network term uses the former. The observer part of $V$ is $tilde(cal(D))^T P tilde(cal(D))$, so its rate is the smallest
generalised eigenvalue of $(S, P)$, $S = Q - I\/2 - c P^T P$, not $lambda_min (S)$.

// ---------------------------------------------------------------- 6. synthesis
= Synthesis of the proof's constants and gains
#if data.synthesis == none [
  Not run for this report.
] else [
  #let syn = data.synthesis
  #syn.summary
  #if "table" in syn [ #table(columns: syn.table.columns, ..syn.table.cells) ]
]

// ---------------------------------------------------------------- 7. claims
= Claims audit
#if data.claims.len() == 0 and (data.simulation == none or data.simulation.claims.len() == 0) [
  The design states no claims.
] else [
  Every number the design's `[claims]` states, beside the value mascot computed. Value claims agree when the
  computed value rounds to the claim at the claim's precision; bound claims ("within ±x %") when the computed
  value is at most the claim.
  #let all = data.claims + if data.simulation != none { data.simulation.claims } else { () }
  #table(columns: (auto, 1fr, auto, auto, auto),
    [*claim*], [*meaning*], [*claimed*], [*computed*], [],
    ..all.map(c => (raw(c.name), c.meaning, c.claimed, c.computed,
      if c.agrees { text(fill: rgb("#1a7f37"))[agrees] } else { text(fill: rgb("#cf222e"), weight: "bold")[disagrees] })).flatten())
]

// ---------------------------------------------------------------- 8. simulation
= Simulation
#if data.simulation == none [
  Not run for this report (`--no-simulate`).
] else [
  #let sim = data.simulation
  #sim.description
  #table(columns: sim.metrics.columns, ..sim.metrics.cells)
  #if "phases" in sim and sim.phases != none [
    *Per phase of the faults:*
    #table(columns: sim.phases.columns, ..sim.phases.cells)
  ]
  #for f in sim.figures [ #fig(f.name, f.caption) ]
  #if "lyapunov" in sim and sim.lyapunov != none [
    == Lyapunov audit
    #sim.lyapunov.text
    #fig("lyapunov", [$V(t)$, $dot(V)(t)$ and the bound $-kappa V + M$ along the simulated trajectory.])
  ]
]

// ---------------------------------------------------------------- 9. generated code
= Generated code
#if data.codegen == none [
  No generated-code validation was run for this report.
] else [
  #data.codegen.text
]

// ---------------------------------------------------------------- 10. sweep
= Sweep
#if data.sweeps.len() == 0 [
  No sweep results were given for this report (`mascot report --sweep RESULTS`, see docs/sweep.md).
] else [
  Summaries of `mascot sweep` results files, every number computed from the file. A case failed when its
  error is anything but a divergence; percentiles interpolate linearly between cases.

  #for sw in data.sweeps [
    #if data.sweeps.len() > 1 { heading(level: 2, sw.title) }
    #sw.summary

    #if sw.figure != none [
      #fig(sw.figure, [The summary figure of #raw(sw.title), written by `mascot sweep` beside the results.], width: 75%)
    ]
    #if sw.worst != none [
      #sw.worst.caption
      #table(columns: sw.worst.header.len(), table.header(..sw.worst.header.map(strong)), ..sw.worst.cells)
    ]
  ]
]

// ---------------------------------------------------------------- 11. assumptions
= Assumptions
Values the design file marks as assumptions (the paper does not give them):
#if data.assumptions.len() == 0 [ none. ] else [ #list(..data.assumptions) ]

Choices mascot makes where the paper is silent or ambiguous:
#table(columns: (auto, 1fr), [*what*], [*choice*], ..data.choices.map(c => (c.what, c.choice)).flatten())
