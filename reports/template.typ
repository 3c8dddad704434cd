// mascot stability report. Data come from data.json (reports/context.py); figures are
// PNG files beside it. Math strings in the data are produced by reports/mathfmt.py.
#let data = json("data.json")
#let meta = data.meta
#let chk = data.check
#let lem = chk.lemma4
#let m(s) = eval(s, mode: "math")
#let ok(flag) = if flag { text(fill: rgb("#1a7f37"))[pass] } else { text(fill: rgb("#cf222e"), weight: "bold")[FAIL] }
#let fig(name, caption, width: 100%) = if name in data.figures {
  [#figure(image(data.figures.at(name), width: width), caption: caption)#label(name)]
}
// "Figure 3" for the figures of these names that were drawn (every figure is referenced in the text)
#let figrefs(names) = names.filter(n => n in data.figures).map(n => ref(label(n))).join(", ", last: " and ")
// Tool prose: segments of text (t), Typst math (m, from reports/mathfmt.py) and code (c).
#let rich(x) = if type(x) == str { x } else if type(x) == array { x.map(s => if "m" in s { m(s.m) } else if "c" in s { raw(s.c) } else { s.t }).join() } else { x }
#let status(s) = if s == "pass" { text(fill: rgb("#1a7f37"))[pass] } else if s == "printed only" { text(fill: rgb("#9a6700"), weight: "bold")[printed only] } else { text(fill: rgb("#cf222e"), weight: "bold")[FAIL] }
#let agree(flag) = if flag { text(fill: rgb("#1a7f37"))[agrees] } else { text(fill: rgb("#cf222e"), weight: "bold")[disagrees] }
#let word = (certified: "CERTIFIED", "rate-only": "RATE-ONLY", "printed-only": "PRINTED-ONLY", "not feasible": "NOT FEASIBLE").at(chk.verdict)
#let tone = (certified: rgb("#1a7f37"), "rate-only": rgb("#9a6700"), "printed-only": rgb("#9a6700"), "not feasible": rgb("#cf222e")).at(chk.verdict)
#let legend = ("certified", "rate-only", "printed-only", "not feasible").map(v => if v == chk.verdict { text(weight: "bold", fill: tone)[#v] } else { text(fill: gray)[#v] }).join([ · ])
#let reg = chk.region
#let simfinal = if data.simulation != none and "final" in data.simulation { data.simulation.final } else { none }
#let allclaims = data.claims + if data.simulation != none { data.simulation.claims } else { () }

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
#show table: set par(justify: false)
#show heading: set block(sticky: true)
#show table: it => block(breakable: false, it)  // a table is never split from its header
#show figure: set block(breakable: false)
#set figure(placement: auto)
#show figure.caption: set text(size: 8.5pt)
#show heading.where(level: 1): set block(above: 1.2em, below: 0.7em)

// ---------------------------------------------------------------- page 1: the answer
#text(17pt, weight: "bold")[Stability report: #meta.name] \
#text(9pt)[Distributed adaptive NN / HODO consensus control after Jin, Chen, Sun, Wang, _IEEE Access_ 11 (2023)
  104393–104404 · #meta.date · design #raw(meta.source), SHA-256 #raw(meta.sha256.slice(0, 16))…]
#v(0.2cm)
#block(fill: luma(245), stroke: 1.5pt + tone, inset: 10pt, radius: 3pt, width: 100%)[
  #text(16pt, weight: "bold", fill: tone)[Verdict: #word]
  #h(1fr) #text(9pt)[#legend]
  #v(0.1cm)
  #set par(justify: false)
  #table(columns: (auto, 1fr), stroke: none, inset: (x: 0pt, y: 3pt), column-gutter: 8pt,
    [*κ as printed* (77)], [#chk.kappa#if chk.binding != none [; binding term: *#chk.binding.term*, agent #chk.binding.agent#if chk.binding.q != none [, $q = #chk.binding.q$]]],
    [*rigorous rate* (68)], [#chk.kappa_rigorous#if chk.binding_rigorous != none [; binding term: *#chk.binding_rigorous.term*, agent #chk.binding_rigorous.agent#if chk.binding_rigorous.q != none [, $q = #chk.binding_rigorous.q$]]],
    [*unbounded terms*], [#if chk.unbounded_text.len() == 0 [none: the proof bounds every term of $dot(V)$] else { chk.unbounded_text.map(rich).join(linebreak()) }],
    [*region*], [#if reg == none [not computed: the rigorous rate is not positive, so no sublevel set of $V$ is invariant.] else if reg.certified [#if chk.switching != none [The graph switches (docs/check.md §5b): every graph's $V_sigma <= p = #reg.p0$ holds throughout, from $V_0 = #reg.V0$, across the jumps (#rich(chk.switching.summary)); ] else [$Omega_p = {V <= p}$ with $p = #reg.p0$ is invariant and holds the initial states ($V_0 = #reg.V0$); ]ultimately $V <= #reg.p_final$, so every agent's tracking error $|y_i - y^d| <= #reg.tracking$ (#reg.tracking_percent % of the leader's amplitude)#if simfinal != none and not simfinal.diverged [; the simulated final error is #calc.round(calc.max(..simfinal.tracking), digits: 4), and the bound is #calc.round(reg.tracking_value / calc.max(..simfinal.tracking), digits: 1) times it].] else [none: #rich(reg.reason).]],
    [*synthesis*], [#if data.synthesis == none [not run] else if "headline" in data.synthesis { rich(data.synthesis.headline) } else [see the Synthesis section]],
    ..if data.refute != none { ([*refute*], rich(data.refute.headline)) } else { () },
    ..if data.simulation != none { ([*simulation*], rich(data.simulation.summary)) } else { () },
  )
  #text(9pt)[#rich(meta.verdict)]
]
#v(0.2cm)
*Every claim of the design, one line each* (details: Theorem 1, Simulation).
#if allclaims.len() == 0 [The design states no claims (`[claims]`), so none is audited.] else {
  table(columns: (auto, 1fr, auto, auto, auto), align: (left, left, right, right, center),
    table.header([*claim*], [*meaning*], [*claimed*], [*computed*], []),
    ..allclaims.map(c => (raw(c.name), rich(c.meaning), c.claimed, c.computed, agree(c.agrees))).flatten())
}
#v(0.2cm)
#text(9pt)[*Contents.* 1 The system · 2 #if lem == none [The directed graph] else [Lemma 4] · 3 Observers · 4 Theorem 1 · 5 Synthesis · 6 Claims audit ·
  7 Simulation · 8 Generated code · 9 Sweep · 10 Assumptions · Appendix (per-agent metrics, tool choices, versions).]
#pagebreak()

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

#block(sticky: true)[*Agents.* Initial states, uncertainties $Delta f_i^q$ and disturbances $d_i^q$:]
#table(columns: (auto, auto, 1fr, 1fr),
  [*agent*], [*$x_i (0)$*], [*uncertainty*], [*disturbance*],
  ..sys.agents.map(a => (
    str(a.index), m(a.x0),
    if a.uncertainty.len() == 0 [0] else { a.uncertainty.map(u => m("Delta f^" + str(u.q) + " = " + u.math)).join(linebreak()) },
    if a.disturbance.len() == 0 [0] else { a.disturbance.map(u => m("d^" + str(u.q) + " = " + u.math)).join(linebreak()) },
  )).flatten()
)

#if sys.agents_omitted > 0 [(The table shows the first #sys.agents.len() agents; #sys.agents_omitted more are not printed.)]

#block(sticky: true)[*Gains* and the proof's free constants ($Q_i^q$, $a_i^q$, $b_i^q$, $pi_i^q$ per subsystem, as the design gives them):]
#table(columns: (auto, auto, auto, auto, auto, 1fr),
  table.header([*agents*], [$k_i$], [$C_i^1, ..., C_i^n$], [$Upsilon_i^q$], [*observer* $k_i^(q ell)$], [*network*]),
  ..data.gains.map(g => (g.agents, g.k, m(g.C), m(g.Upsilon), m(g.observer), m(g.network))).flatten()
)
#table(columns: (auto, 1fr),
  table.header([*agents*], [*constants of the proof* ($Q$, $a$, $b$, $pi$)]),
  ..data.gains.map(g => (g.agents, m(g.analysis))).flatten()
)

// ---------------------------------------------------------------- 3. Lemma 4
#if lem == none [
= The directed graph
#let dg = chk.digraph
#grid(columns: (1fr, 4.6cm), gutter: 8pt,
  [#if dg.L_tilde != none [ $ tilde(L) = L + H = #m(dg.L_tilde) $ ] else [ ($tilde(L)$ is not printed for #sys.N agents.) ]],
  if "graph" in data.figures { image(data.figures.graph, width: 100%) })
#text(8.5pt)[The communication graph (right): followers 1…N (blue), the virtual leader 0 (red), pinning links $h_i$ (dashed); an arrow $j -> i$ is a link agent $i$ receives and $j$ does not.]

The graph is directed, so Lemma 4 (a symmetric $L + H$) and the printed $kappa$ of (77) do not apply.
Every agent is reached from the leader, and $tilde(L)$ is a nonsingular M-matrix: the smallest real part of its
eigenvalues is #dg.min_re #ok(dg.m_matrix). With
#if dg.closed_form [$p = tilde(L)^(-T) bold(1)$] else [the given $p$]#if dg.p != none [ $= #m(dg.p)$],
$P = "diag"(p)$, the matrix $Q = P tilde(L) + tilde(L)^T P$ has eigenvalues from #dg.q_min to #dg.q_max and a
Cholesky factor #ok(dg.cholesky). The Lyapunov function weighs the agents:
$V = 1/2 sum_i p_i |z_i^1|^2 + sum_i w_i V_i$ with $w_i = p_i tilde(L)_(i i)$#if dg.w != none [ $= #m(dg.w)$]
(docs/check.md §4f); its rate is the smallest eigenvalue of the comparison matrix of the couplings the
direction leaves#if dg.kappa0 != none [ (#dg.kappa0 before the leader's signals)].
] else [
= Lemma 4: the graph
#grid(columns: (1fr, 4.6cm), gutter: 8pt,
  [#if lem.L != none [ $ L = #m(lem.L), quad H = #m(lem.H) $ ] else [ ($L$ and $H$ are not printed for #sys.N agents.) ]],
  if "graph" in data.figures { image(data.figures.graph, width: 100%) })
#text(8.5pt)[The communication graph (right): followers 1…N (blue), the virtual leader 0 (red), pinning links $h_i$ (dashed).]

$cal(L)(tilde(L)) = (L + H) times.o I_m$ has the eigenvalues #lem.eigs (each $m$ times);
it is positive definite: #ok(lem.pd). $lambda_min = #lem.lambda_min$, $lambda_max = #lem.lambda_max$,
$lambda_max (Delta) = 1 \/ lambda_min = #lem.lmd$ with $Delta = cal(L)(tilde(L))^(-1)$ (28).
#if lem.components == 1 [The graph is connected and pinned.] else [The graph has #lem.components connected components, each pinned.]

The identity (20), $1/2 X^T cal(L)(tilde(L)) X = 1/2 (Z + ϖ)^T Delta (Z + ϖ) = 1/2 (Z + ϖ)^T X$, was verified
*symbolically* (CasADi, $z_i^1$ built from (16) over each agent's neighbours): the difference polynomials
vanish to #lem.residual. #ok(lem.identity)
]

#if chk.topologies.len() > 1 [
  *Under the design's faults* the graph switches; Lemma 4 for every topology (the first is fault-free).
  #if chk.switching != none [
    #let sw = chk.switching
    The faults only switch the graph, so the verdict covers the schedule (docs/check.md §5b): each graph has its
    rate (#sw.rates), a switch multiplies V by at most $mu = #sw.mu$ (the largest jump factor of the
    coordinates), and with $kappa = #sw.kappa$ the average dwell time must exceed $ln mu \/ kappa = #sw.required$ s
    (the schedule's shortest dwell: #sw.min_dwell s). #rich(sw.text)
    #if "schedule" in data.figures [
      #figure(image(data.figures.schedule, width: 100%),
        caption: [The graph in force over time (the bars) and every switch (the grey lines); each graph's rate on the left.])
    ]
  ] else [
    Theorem 1 assumes a fixed graph, so the verdict below is for the fault-free one.
  ]
  #if chk.topologies_distinct != none [
    Lemma 4 over the schedule's #chk.topologies.len() intervals, one row per distinct result (graphs with the same
    spectrum share a row; the figure shows which graph is in force when):
    #table(columns: 5, [*first from (s)*], [*intervals*], [*positive definite*], [$lambda_min$], [$lambda_max (Delta)$],
      ..chk.topologies_distinct.map(t => (t.first, str(t.count), ok(t.pd), t.lambda_min, t.lmd)).flatten())
  ] else [
    #table(columns: 5, [*from (s)*], [*to (s)*], [*positive definite*], [$lambda_min$], [$lambda_max (Delta)$],
      ..chk.topologies.map(t => (t.start, t.end, ok(t.pd), t.lambda_min, t.lmd)).flatten())
  ]
]

// ---------------------------------------------------------------- 4. observers
= Observers: (14) and the Lyapunov equation (15)
#if chk.observers.len() == 0 [The design has no disturbance observer.] else [
  For each agent and observer subsystem, $K_i^q$ is the Jacobian of the observer error dynamics derived
  symbolically from (9)–(12); $P_i^q$ solves $K^T P + P K = -Q$ (scipy), cross-checked by the Kronecker form solved by LU.
  #for o in chk.observers [
    #block(sticky: true)[*Agents #o.agents, subsystem #box[$q = #o.q$]:* the observer matrix]
    $ K = #m(o.K) $

    has the eigenvalues #o.eig (Hurwitz: #ok(o.hurwitz)). $lambda(P) in [#o.P_min, #o.P_max]$; the residual of
    (15) is #o.residual, and scipy and the Kronecker form differ by #o.backend.
  ]
]

// ---------------------------------------------------------------- 5. Theorem 1
= Theorem 1: the inequalities and κ
#if chk.conditions.len() > 0 [
Condition C1 of Section III: $lambda_min (C_i^1) >= k_i/2 lambda_max (Delta) + 1/2 (overline(lambda)_i^1 + 1)$.
#table(columns: 6, table.header([*condition*], [*agents*], [*lhs*], [*rhs*], [*margin*], []),
  ..chk.conditions.map(c => (c.name, c.agents, c.lhs, c.rhs, c.margin, ok(c.holds))).flatten())
] else if lem == none [
Condition C1 and the printed $kappa$ need $lambda_max (Delta)$ of a symmetric $L + H$: a directed graph has neither.
]

#if lem == none [
#block(sticky: true)[The entries of the rate of the weighted Lyapunov function (docs/check.md §4f): on the diagonal of
the comparison matrix each agent's entries of §4 (the consensus entry scaled by $tilde(L)_(i i)$), and the
*coupling* entry, its smallest eigenvalue, which is the rate:]
] else [
#block(sticky: true)[The terms of $kappa$ in (77), as printed, and beside each the rate that actually follows from
the Lyapunov function (68) (V weighs $z$, $epsilon$, $tilde(W)$ by $1/2$ and $tilde(cal(D))$ by $P$; see the notes
below):]
]
#let formula = (
  "k": $k_i$ + " (rigorous: " + $2[lambda_min (C_i^1) - (overline(lambda)_i^1 + 1)\/2] \/ lambda_max (Delta)$ + ")",
  "virtual": $lambda_min (C_i^q) - (overline(lambda)_i^q + 1)\/2$,
  "final": $lambda_min (C_i^n) - 1\/2$,
  "filter": $lambda_min ((Upsilon_i^q)^(-1)) - 1$,
  "observer": $lambda_min (Q_i^q - I\/2 - c P_i^(q T) P_i^q)$,
  "network": $lambda_i^q (1 - 1\/(2 pi_i^q)) - b_i^q sum_ell iota lambda_max (Gamma^(-1) k^(q ell T) k^(q ell) Gamma^(-1))$,
)
#table(columns: (auto, 1fr, auto, auto, auto, auto), align: (left, left, center, right, right, center),
  table.header([*term*], if lem == none [*formula*] else [*formula (printed)*], [*agents, q*], [*printed*], [*rigorous*], [*both > 0*]),
  ..chk.terms.map(t => (t.term + if t.note != none [#super(t.note)], if "text" in t { rich(t.text) } else { formula.at(t.term, default: t.term) }, t.agents + (if t.q != "" { ", " + t.q } else { "" }),
    t.printed, t.rigorous, status(t.status))).flatten())
In the observer term $c = 1\/a + 1\/b$ where the subsystem also carries a network, else $1\/a$.
#for n in chk.term_notes [

  #text(8.5pt)[#super(n.mark) #rich(n.text)]
]

As printed, $kappa = #chk.kappa$#if chk.binding != none [, set by the *#chk.binding.term* term of agent #chk.binding.agent#if chk.binding.q != none [ ($q = #chk.binding.q$)]]. The rigorous rate is #chk.kappa_rigorous#if chk.binding_rigorous != none [, set by the *#chk.binding_rigorous.term* term of agent #chk.binding_rigorous.agent#if chk.binding_rigorous.q != none [ ($q = #chk.binding_rigorous.q$)]].
The verdict is *#chk.verdict*: the printed κ is #if chk.feasible [positive] else [*not* positive] and the
rigorous rate is #if chk.feasible_rigorous [positive.] else [*not* positive.]
#if chk.other_reasons.len() > 0 [
  #list(..chk.other_reasons.map(rich))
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

#if data.refute != none [
  == Counterexamples (`mascot refute`)
  #rich(data.refute.headline) A state refutes a rate when $dot(V) + kappa V - M > 0$ there, $M$ taken at that
  state: the smallest $M$ for which the theorem's hypotheses hold there (docs/check.md, Refute). Not refuted is
  no proof: no counterexample was found in the region with these starts.
  #list(..data.refute.lines.map(rich))
  #let rnames = range(data.refute.figures.len()).map(i => "refute" + str(i))
  #if rnames.any(n => n in data.figures) [#figrefs(rnames) #if rnames.filter(n => n in data.figures).len() > 1 [show] else [shows] $V$ along the counterexample's run.]
  #for (i, f) in data.refute.figures.enumerate() { fig("refute" + str(i), f.caption, width: 85%) }
]

// ---------------------------------------------------------------- 6. synthesis
= Synthesis of the proof's constants and gains
#if data.synthesis == none [
  Not run for this report.
] else [
  #let syn = data.synthesis
  #rich(syn.summary)
  #if "table" in syn [ #table(columns: syn.table.columns, table.header(..syn.table.cells.slice(0, syn.table.columns).map(c => strong(rich(c)))), ..syn.table.cells.slice(syn.table.columns).map(rich)) ]
]

// ---------------------------------------------------------------- 7. claims
= Claims audit
#if allclaims.len() == 0 [The design states no claims.] else [
  The table on page 1 sets every number the design's `[claims]` states beside the value mascot computed. Value
  claims agree when the computed value rounds to the claim at the claim's precision; bound claims ("within ±x %")
  when the computed value is at most the claim.
]

// ---------------------------------------------------------------- 8. simulation
= Simulation
#if data.simulation == none [
  Not run for this report (`--no-simulate`).
] else [
  #let sim = data.simulation
  #block(sticky: true)[#rich(sim.description) #if sim.figures.any(f => f.name in data.figures) [#figrefs(sim.figures.map(f => f.name)) draw the runs. ]Per agent and run the final-window numbers are in the appendix; the largest over the
  agents:]
  #table(columns: sim.brief.columns, align: (left, left, right, right),
    table.header(..sim.brief.cells.slice(0, sim.brief.columns).map(strong)), ..sim.brief.cells.slice(sim.brief.columns).map(rich))
  #if "observer_notes" in sim [ #rich(sim.observer_notes) ]
  #if "phases" in sim and sim.phases != none [
    *Per phase of the faults:*
    #table(columns: sim.phases.columns, ..sim.phases.cells)
  ]
  #for f in sim.figures [ #fig(f.name, f.caption) ]
  #if "lyapunov" in sim and sim.lyapunov != none [
    == Lyapunov audit
    #if "lyapunov" in data.figures [#ref(label("lyapunov")) draws $V$, its parts, and $dot(V)$ against the bound. ]#rich(sim.lyapunov.text)
    #if sim.lyapunov.items.len() > 0 [ #list(..sim.lyapunov.items.map(rich)) ]
    #fig("lyapunov", [$V(t)$, $dot(V)(t)$ and the bound $-kappa V + M$ along the simulated trajectory.])
  ]
  #place.flush()  // the section's figures before the next section
]

// ---------------------------------------------------------------- 9. generated code
= Generated code
#if data.codegen == none [
  No generated-code validation was run for this report.
] else [
  #rich(data.codegen.text)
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

    #if sw.figure != none and sw.figure in data.figures [#ref(label(sw.figure)) is the sweep's summary figure.]
    #if sw.figure != none [
      #fig(sw.figure, [The summary figure of #raw(sw.title), written by `mascot sweep` beside the results.], width: 75%)
    ]
    #if sw.worst != none [
      #block(sticky: true)[#sw.worst.caption]
      #table(columns: sw.worst.header.len(), table.header(..sw.worst.header.map(strong)), ..sw.worst.cells)
    ]
  ]
]

// ---------------------------------------------------------------- 11. assumptions
= Assumptions
#block(sticky: true)[Values the design file marks as assumptions (the paper does not give them):]
#if data.assumptions.len() == 0 [ none. ] else [ #list(..data.assumptions.map(rich)) ]

// ---------------------------------------------------------------- appendix
#set heading(numbering: "A.1")
#counter(heading).update(0)
= Appendix
#if data.simulation != none [
  == Final-window metrics per agent
  #let sim = data.simulation
  #block(sticky: true)[The largest |component| over the final window (the last 25 % of the horizon), per agent and
  run; percent of the leader's amplitude $A$; peak $|u|$ over the whole run.]
  #show table: it => it
  #table(columns: sim.metrics.columns, align: (left, left, left, right, right, right, right, right),
    table.header(repeat: true, ..sim.metrics.cells.slice(0, sim.metrics.columns).map(strong)),
    ..sim.metrics.cells.slice(sim.metrics.columns).map(rich))
]
== Choices mascot makes where the paper is silent or ambiguous
#table(columns: (auto, 1fr), table.header([*what*], [*choice*]), ..data.choices.map(c => (rich(c.what), rich(c.choice))).flatten())
== Versions
Produced by #meta.versions.map(v => v.name + " " + v.version).join(", "). Design #raw(meta.source), SHA-256 #raw(meta.sha256).
