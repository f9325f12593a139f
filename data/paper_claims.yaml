# Every quantitative or checkable claim of the paper, each written once.
#
# Paper: E. Jamalinia, Z. Zhang, J. Khazaei, R. S. Blum, "Data-Driven Dynamic State
# Estimation of Photovoltaic Systems via Sparse Regression Unscented Kalman Filter".
#
# Schema (checked by pvdse_helpers.claims.validate_ledger):
#   id           unique; table1|table2.<row>.<col>, sim.*, ident.*, model.*, obs.*,
#                ukf.*, gamma.*, noise.*, rg.*, mg.*  (see CONTRIBUTING.md)
#   where        table, section or figure of the paper
#   statement    what the paper claims, in words
#   paper_value  the paper's number, bool, string or list
#   unit         where it has one (SI)
#   compare      relative|absolute {tol}, equal {expected (optional)}, at_most,
#                at_least, qualitative {criterion: how the book judges it}
#   notebook     the chapter that reproduces it
#   kept, gamma  Table 1/2 entries only: kept (true) or removed (false) at that gamma
#
# Tables 1 and 2: every nonzero printed entry. In the LaTeX source a \cellcolor cell is
# kept, a \color{black!..} (grey) cell is removed by Algorithm 1's threshold. A removed
# entry's claim is that the threshold sets it to zero at that gamma: its paper_value is
# the printed pre-threshold value and its compare is `equal` to 0. Table 1 (gamma = 8)
# removes the 38.17 (1/L) terms and the w0 terms of the capacitor rows; Table 2
# (gamma = 15) keeps them. The spurious 2.31, 8.52, 25.17, 35.8 and 15.31 (terms the
# physical model does not have) are removed in both.
# Kept entries are compared within 2 % (chosen here: the paper prints two decimals of
# coefficients that follow from R, L, Cf and Cdc, and a sound identification on
# noise-smoothed data should land within a few tenths of a percent to a few percent).
claims:
- id: table1.x1.dx1
  where: Table 1
  statement: coefficient of x1 (I1d) in dx1/dt, gamma = 8, kept; physics -Rc/Lc
  paper_value: -133.58
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 8
  notebook: 02_identification
- id: table1.x1.dx2
  where: Table 1
  statement: coefficient of x1 (I1d) in dx2/dt, gamma = 8, kept; physics -w0
  paper_value: -377
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 8
  notebook: 02_identification
- id: table1.x1.dx3
  where: Table 1
  statement: coefficient of x1 (I1d) in dx3/dt, gamma = 8, removed by the threshold; not in the physical model (spurious)
  paper_value: 2.31
  unit: 1/s
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 8
  notebook: 02_identification
- id: table1.x1.dx5
  where: Table 1
  statement: coefficient of x1 (I1d) in dx5/dt, gamma = 8, kept; physics 1/Cf
  paper_value: 4000
  unit: 1/F
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 8
  notebook: 02_identification
- id: table1.x2.dx1
  where: Table 1
  statement: coefficient of x2 (I1q) in dx1/dt, gamma = 8, kept; physics w0
  paper_value: 377
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 8
  notebook: 02_identification
- id: table1.x2.dx2
  where: Table 1
  statement: coefficient of x2 (I1q) in dx2/dt, gamma = 8, kept; physics -Rc/Lc
  paper_value: -133.58
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 8
  notebook: 02_identification
- id: table1.x2.dx4
  where: Table 1
  statement: coefficient of x2 (I1q) in dx4/dt, gamma = 8, removed by the threshold; not in the physical model (spurious)
  paper_value: 8.52
  unit: 1/s
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 8
  notebook: 02_identification
- id: table1.x2.dx6
  where: Table 1
  statement: coefficient of x2 (I1q) in dx6/dt, gamma = 8, kept; physics 1/Cf
  paper_value: 4000
  unit: 1/F
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 8
  notebook: 02_identification
- id: table1.x3.dx3
  where: Table 1
  statement: coefficient of x3 (Iod) in dx3/dt, gamma = 8, kept; physics -Rg/Lg
  paper_value: -133.58
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 8
  notebook: 02_identification
- id: table1.x3.dx4
  where: Table 1
  statement: coefficient of x3 (Iod) in dx4/dt, gamma = 8, kept; physics -w0
  paper_value: -377
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 8
  notebook: 02_identification
- id: table1.x3.dx5
  where: Table 1
  statement: coefficient of x3 (Iod) in dx5/dt, gamma = 8, kept; physics -1/Cf
  paper_value: -4000
  unit: 1/F
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 8
  notebook: 02_identification
- id: table1.x3.dx6
  where: Table 1
  statement: coefficient of x3 (Iod) in dx6/dt, gamma = 8, removed by the threshold; not in the physical model (spurious)
  paper_value: 25.17
  unit: 1/F
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 8
  notebook: 02_identification
- id: table1.x4.dx3
  where: Table 1
  statement: coefficient of x4 (Ioq) in dx3/dt, gamma = 8, kept; physics w0
  paper_value: 377
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 8
  notebook: 02_identification
- id: table1.x4.dx4
  where: Table 1
  statement: coefficient of x4 (Ioq) in dx4/dt, gamma = 8, kept; physics -Rg/Lg
  paper_value: -133.58
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 8
  notebook: 02_identification
- id: table1.x4.dx5
  where: Table 1
  statement: coefficient of x4 (Ioq) in dx5/dt, gamma = 8, removed by the threshold; not in the physical model (spurious)
  paper_value: 35.8
  unit: 1/F
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 8
  notebook: 02_identification
- id: table1.x4.dx6
  where: Table 1
  statement: coefficient of x4 (Ioq) in dx6/dt, gamma = 8, kept; physics -1/Cf
  paper_value: -4000
  unit: 1/F
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 8
  notebook: 02_identification
- id: table1.x5.dx1
  where: Table 1
  statement: coefficient of x5 (Vod) in dx1/dt, gamma = 8, removed by the threshold; physics -1/Lc
  paper_value: -38.17
  unit: 1/H
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 8
  notebook: 02_identification
- id: table1.x5.dx3
  where: Table 1
  statement: coefficient of x5 (Vod) in dx3/dt, gamma = 8, removed by the threshold; physics 1/Lg
  paper_value: 38.17
  unit: 1/H
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 8
  notebook: 02_identification
- id: table1.x5.dx6
  where: Table 1
  statement: coefficient of x5 (Vod) in dx6/dt, gamma = 8, removed by the threshold; physics -w0
  paper_value: -377
  unit: 1/s
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 8
  notebook: 02_identification
- id: table1.x6.dx2
  where: Table 1
  statement: coefficient of x6 (Voq) in dx2/dt, gamma = 8, removed by the threshold; physics -1/Lc
  paper_value: -38.17
  unit: 1/H
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 8
  notebook: 02_identification
- id: table1.x6.dx4
  where: Table 1
  statement: coefficient of x6 (Voq) in dx4/dt, gamma = 8, removed by the threshold; physics 1/Lg
  paper_value: 38.17
  unit: 1/H
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 8
  notebook: 02_identification
- id: table1.x6.dx5
  where: Table 1
  statement: coefficient of x6 (Voq) in dx5/dt, gamma = 8, removed by the threshold; physics w0
  paper_value: 377
  unit: 1/s
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 8
  notebook: 02_identification
- id: table1.x7.dx7
  where: Table 1
  statement: coefficient of x7 (Vdc) in dx7/dt, gamma = 8, removed by the threshold; not in the physical model (spurious)
  paper_value: 15.31
  unit: 1/s
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 8
  notebook: 02_identification
- id: table1.u1.dx1
  where: Table 1
  statement: coefficient of u1 (Vcd) in dx1/dt, gamma = 8, removed by the threshold; physics 1/Lc
  paper_value: 38.17
  unit: 1/H
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 8
  notebook: 02_identification
- id: table1.u2.dx2
  where: Table 1
  statement: coefficient of u2 (Vcq) in dx2/dt, gamma = 8, removed by the threshold; physics 1/Lc
  paper_value: 38.17
  unit: 1/H
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 8
  notebook: 02_identification
- id: table1.u3.dx3
  where: Table 1
  statement: coefficient of u3 (Vgd) in dx3/dt, gamma = 8, removed by the threshold; physics -1/Lg
  paper_value: -38.17
  unit: 1/H
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 8
  notebook: 02_identification
- id: table1.u4.dx4
  where: Table 1
  statement: coefficient of u4 (Vgq) in dx4/dt, gamma = 8, removed by the threshold; physics -1/Lg
  paper_value: -38.17
  unit: 1/H
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 8
  notebook: 02_identification
- id: table1.u6.dx7
  where: Table 1
  statement: coefficient of u6 (Ipv) in dx7/dt, gamma = 8, kept; physics 1/Cdc
  paper_value: 166.66
  unit: 1/F
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 8
  notebook: 02_identification
- id: table1.x3x5/x7.dx7
  where: Table 1
  statement: coefficient of x3x5/x7 (Iod*Vod/Vdc) in dx7/dt, gamma = 8, kept; physics -3/(2 Cdc)
  paper_value: -250
  unit: 1/F
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 8
  notebook: 02_identification
- id: table2.x1.dx1
  where: Table 2
  statement: coefficient of x1 (I1d) in dx1/dt, gamma = 15, kept; physics -Rc/Lc
  paper_value: -133.58
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x1.dx2
  where: Table 2
  statement: coefficient of x1 (I1d) in dx2/dt, gamma = 15, kept; physics -w0
  paper_value: -377
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x1.dx3
  where: Table 2
  statement: coefficient of x1 (I1d) in dx3/dt, gamma = 15, removed by the threshold; not in the physical model (spurious)
  paper_value: 2.31
  unit: 1/s
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 15
  notebook: 02_identification
- id: table2.x1.dx5
  where: Table 2
  statement: coefficient of x1 (I1d) in dx5/dt, gamma = 15, kept; physics 1/Cf
  paper_value: 4000
  unit: 1/F
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x2.dx1
  where: Table 2
  statement: coefficient of x2 (I1q) in dx1/dt, gamma = 15, kept; physics w0
  paper_value: 377
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x2.dx2
  where: Table 2
  statement: coefficient of x2 (I1q) in dx2/dt, gamma = 15, kept; physics -Rc/Lc
  paper_value: -133.58
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x2.dx4
  where: Table 2
  statement: coefficient of x2 (I1q) in dx4/dt, gamma = 15, removed by the threshold; not in the physical model (spurious)
  paper_value: 8.52
  unit: 1/s
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 15
  notebook: 02_identification
- id: table2.x2.dx6
  where: Table 2
  statement: coefficient of x2 (I1q) in dx6/dt, gamma = 15, kept; physics 1/Cf
  paper_value: 4000
  unit: 1/F
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x3.dx3
  where: Table 2
  statement: coefficient of x3 (Iod) in dx3/dt, gamma = 15, kept; physics -Rg/Lg
  paper_value: -133.58
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x3.dx4
  where: Table 2
  statement: coefficient of x3 (Iod) in dx4/dt, gamma = 15, kept; physics -w0
  paper_value: -377
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x3.dx5
  where: Table 2
  statement: coefficient of x3 (Iod) in dx5/dt, gamma = 15, kept; physics -1/Cf
  paper_value: -4000
  unit: 1/F
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x3.dx6
  where: Table 2
  statement: coefficient of x3 (Iod) in dx6/dt, gamma = 15, removed by the threshold; not in the physical model (spurious)
  paper_value: 25.17
  unit: 1/F
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 15
  notebook: 02_identification
- id: table2.x4.dx3
  where: Table 2
  statement: coefficient of x4 (Ioq) in dx3/dt, gamma = 15, kept; physics w0
  paper_value: 377
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x4.dx4
  where: Table 2
  statement: coefficient of x4 (Ioq) in dx4/dt, gamma = 15, kept; physics -Rg/Lg
  paper_value: -133.58
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x4.dx5
  where: Table 2
  statement: coefficient of x4 (Ioq) in dx5/dt, gamma = 15, removed by the threshold; not in the physical model (spurious)
  paper_value: 35.8
  unit: 1/F
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 15
  notebook: 02_identification
- id: table2.x4.dx6
  where: Table 2
  statement: coefficient of x4 (Ioq) in dx6/dt, gamma = 15, kept; physics -1/Cf
  paper_value: -4000
  unit: 1/F
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x5.dx1
  where: Table 2
  statement: coefficient of x5 (Vod) in dx1/dt, gamma = 15, kept; physics -1/Lc
  paper_value: -38.17
  unit: 1/H
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x5.dx3
  where: Table 2
  statement: coefficient of x5 (Vod) in dx3/dt, gamma = 15, kept; physics 1/Lg
  paper_value: 38.17
  unit: 1/H
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x5.dx6
  where: Table 2
  statement: coefficient of x5 (Vod) in dx6/dt, gamma = 15, kept; physics -w0
  paper_value: -377
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x6.dx2
  where: Table 2
  statement: coefficient of x6 (Voq) in dx2/dt, gamma = 15, kept; physics -1/Lc
  paper_value: -38.17
  unit: 1/H
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x6.dx4
  where: Table 2
  statement: coefficient of x6 (Voq) in dx4/dt, gamma = 15, kept; physics 1/Lg
  paper_value: 38.17
  unit: 1/H
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x6.dx5
  where: Table 2
  statement: coefficient of x6 (Voq) in dx5/dt, gamma = 15, kept; physics w0
  paper_value: 377
  unit: 1/s
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x7.dx7
  where: Table 2
  statement: coefficient of x7 (Vdc) in dx7/dt, gamma = 15, removed by the threshold; not in the physical model (spurious)
  paper_value: 15.31
  unit: 1/s
  compare: {kind: equal, expected: 0}
  kept: false
  gamma: 15
  notebook: 02_identification
- id: table2.u1.dx1
  where: Table 2
  statement: coefficient of u1 (Vcd) in dx1/dt, gamma = 15, kept; physics 1/Lc
  paper_value: 38.17
  unit: 1/H
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.u2.dx2
  where: Table 2
  statement: coefficient of u2 (Vcq) in dx2/dt, gamma = 15, kept; physics 1/Lc
  paper_value: 38.17
  unit: 1/H
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.u3.dx3
  where: Table 2
  statement: coefficient of u3 (Vgd) in dx3/dt, gamma = 15, kept; physics -1/Lg
  paper_value: -38.17
  unit: 1/H
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.u4.dx4
  where: Table 2
  statement: coefficient of u4 (Vgq) in dx4/dt, gamma = 15, kept; physics -1/Lg
  paper_value: -38.17
  unit: 1/H
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.u6.dx7
  where: Table 2
  statement: coefficient of u6 (Ipv) in dx7/dt, gamma = 15, kept; physics 1/Cdc
  paper_value: 166.66
  unit: 1/F
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
- id: table2.x3x5/x7.dx7
  where: Table 2
  statement: coefficient of x3x5/x7 (Iod*Vod/Vdc) in dx7/dt, gamma = 15, kept; physics -3/(2 Cdc)
  paper_value: -250
  unit: 1/F
  compare: {kind: relative, tol: 0.02}
  kept: true
  gamma: 15
  notebook: 02_identification
# ---------------------------------------------------------------- identification
- id: ident.spurious_removed
  where: Tables 1-2
  statement: the pre-threshold entries the physical model lacks (x1->dx3 2.31, x2->dx4 8.52, x3->dx6 25.17, x4->dx5 35.8, x7->dx7 15.31) are removed at both gamma = 8 and gamma = 15
  paper_value: true
  compare: {kind: qualitative, criterion: "at gamma = 8 and 15 the identified Xi has zero in all five cells, in more than half of the excitation and noise draws (the least-squares values before thresholding are reported beside it, not judged)"}
  notebook: 02_identification
- id: ident.matches_physics
  where: Section III-4, after Table 2
  statement: the identified coefficients closely match the physical model
  paper_value: true
  compare: {kind: qualitative, criterion: "at gamma = 15, with the re-fit (STLS) of Section III-3, the identified support equals the physical model's and every kept coefficient is within 2 % of the exact one, in more than half of the excitation and noise draws"}
  notebook: 02_identification
- id: ident.table1_agreement
  where: Table 1
  statement: Algorithm 1 at gamma = 8 on the identification data agrees with Table 1 on at least 29 of its 29 printed entries (kept ones as printed, grey ones removed)
  paper_value: 29
  compare: {kind: at_least}
  notebook: 02_identification
- id: ident.table2_agreement
  where: Table 2
  statement: Algorithm 1 at gamma = 15 on the identification data agrees with Table 2 on at least 29 of its 29 printed entries (kept ones as printed, grey ones removed)
  paper_value: 29
  compare: {kind: at_least}
  notebook: 02_identification
- id: ident.window
  where: Section III-4
  statement: identification data are collected over 0.5 s at a sampling resolution of 1e-4 s (5000 samples)
  paper_value: 0.5
  unit: s
  compare: {kind: equal}
  notebook: 02_identification
- id: ident.library
  where: Section III-4
  statement: the library of candidate functions holds linear terms, polynomials up to degree 3 and sinusoidal functions (Tables 1-2 also show the rational term x3*x5/x7)
  paper_value: linear, polynomials to degree 3, sinusoids
  compare: {kind: qualitative, criterion: "the chapter identifies with that library (plus the rational term) and reports whether it recovers Tables 1-2, or shows why not"}
  notebook: 02_identification
- id: ident.smoothing
  where: Section III-1
  statement: measured data are smoothed with a Savitzky-Golay filter before identification
  paper_value: Savitzky-Golay
  compare: {kind: equal}
  notebook: 02_identification
- id: ident.threshold_rule
  where: Algorithm 1
  statement: "Algorithm 1 sets Xi(i, j) to zero when |Xi(i, j)| < mu_j / gamma, mu_j the dominant element of column j of the least-squares Xi; applied to the exact coefficients it gives the kept/removed pattern of Tables 1 and 2"
  paper_value: true
  compare: {kind: qualitative, criterion: "with mu_j the largest absolute coefficient of column j, thresholding the exact Xi at gamma = 8 and 15 removes exactly the grey cells of Tables 1 and 2, and thresholding the paper's own printed columns gives their kept/grey marks; corrected when the printed max(Xi(:, j)) contradicts those marks and the absolute value does not"}
  notebook: 02_identification
# ---------------------------------------------------------------- model (Section II)
- id: model.ac_matrix_signs
  where: Section II-A, matrix A
  statement: the printed A has +w0 in both capacitor rows (A[5,6] = A[6,5] = w0), while Table 1 has +w0*Voq in dVod/dt and -w0*Vod in dVoq/dt; the book uses Table 1's signs
  paper_value: "A[5,6] = A[6,5] = +w0"
  compare: {kind: qualitative, criterion: "the book's plant has dVod/dt coefficient +w0 on Voq and dVoq/dt coefficient -w0 on Vod, matching Table 1, and the chapter lists the correction"}
  notebook: 01_models
- id: model.b_columns
  where: Section II-A, matrix B
  statement: the printed B has 5 columns for the 6 inputs u = [Vcd, Vcq, Vgd, Vgq, w0, Ipv]; the book's B has one column per input
  paper_value: 5
  compare: {kind: qualitative, criterion: "the book's input matrix has 6 columns (w0 and Ipv columns zero in the ac rows) and the chapter lists the correction"}
  notebook: 01_models
- id: model.dc_link_term
  where: Section II-A, eq. (4)
  statement: the printed DC-link equation uses Vgd*Iod/Vdc, while Table 1's feature is x3*x5/x7 = Iod*Vod/Vdc (the d-axis part of the grid-side power at the point of common coupling); the book uses Iod*Vod/Vdc. The q-axis term Ioq*Voq/Vdc of the book's plant is not part of this correction (ext.model.q_power_term)
  paper_value: "-3/(2 Cdc) * Vgd*Iod/Vdc"
  compare: {kind: qualitative, criterion: "the book's dVdc/dt uses Iod*Vod/Vdc with coefficient -3/(2 Cdc) = -250 1/F, matching Table 1, and the chapter lists the correction"}
  notebook: 01_models
- id: model.idc_typo
  where: Section II-B, eq. (13)
  statement: the printed Idc = 3/(2 Vdc) (Vod*Iod + Voq*Voq) repeats Voq; the power balance (12) gives Voq*Ioq
  paper_value: "Idc = 3/(2 Vdc) (Vod Iod + Voq Voq)"
  compare: {kind: qualitative, criterion: "the book's two-stage plant uses Idc = 3/(2 Vdc) (Vod Iod + Voq Ioq), satisfies the power balance (12) at the operating point, and the chapter lists the correction"}
  notebook: 01_models
- id: model.table1_parameters
  where: Table 1, Section II
  statement: Table 1's coefficients imply R = 3.5 ohm and L = 26.2 mH (R/L = 133.58 1/s, 1/L = 38.17 1/H), Cf = 250 uF (1/Cf = 4000 1/F), Cdc = 6 mF (1/Cdc = 166.66 1/F, -3/(2 Cdc) = -250 1/F), w0 = 377 rad/s; the book's parameters are read off these entries, so the check is one of consistency (one set of five ratios explains every kept entry), not an independent reproduction of Table 1
  paper_value: true
  compare: {kind: qualitative, criterion: "the exact Xi of the book's single-stage plant reproduces every kept Table 1/2 coefficient within 2 %"}
  notebook: 01_models
# ---------------------------------------------------------------- simulation settings
- id: sim.dt
  where: Section V-A
  statement: the PV systems are simulated with a sample time of 0.1 ms
  paper_value: 1.0e-4
  unit: s
  compare: {kind: equal}
  notebook: 04_ukf
- id: sim.pmu_period
  where: Section V-A
  statement: measurements come at the PMU rate of 0.01 s and are linearly interpolated to the filter's sample time
  paper_value: 0.01
  unit: s
  compare: {kind: equal}
  notebook: 04_ukf
# ---------------------------------------------------------------- observability
- id: obs.ac_full_rank
  where: Section IV-B
  statement: the linear ac subsystem (matrix A) with y = [x5, x6] has a full-rank observability matrix
  paper_value: true
  compare: {kind: qualitative, criterion: "rank of [C; CA; ...; CA^5] equals 6 for C selecting Vod and Voq, with a stated numerical tolerance"}
  notebook: 03_observability
- id: obs.single_stage_needs_vdc
  where: Section IV-B
  statement: the dc subsystem of the single-stage system is the single state x7, so it is observable only if x7 (Vdc) is measured
  paper_value: true
  compare: {kind: qualitative, criterion: "the single-stage system (linearised at the operating point, and numerically on the identified model) is observable with y = [x5, x6, x7] and not with y = [x5, x6]"}
  notebook: 03_observability
- id: obs.two_stage_dc_one_of_two
  where: Section IV-B
  statement: the dc subsystem of the two-stage system has two states, and measuring one of them suffices for its observability
  paper_value: true
  compare: {kind: qualitative, criterion: "the two-stage dc subsystem (Vdc, Ipv) is observable from Vdc alone and from Ipv alone (rank test at the operating point)"}
  notebook: 03_observability
- id: obs.single_stage_y567
  where: Section IV-B
  statement: with y = [x5, x6, x7] the single-stage system is observable
  paper_value: true
  compare: {kind: qualitative, criterion: "full-rank observability matrix of the single-stage linearisation with C selecting Vod, Voq, Vdc"}
  notebook: 03_observability
- id: obs.two_stage_y567
  where: Section IV-B
  statement: with y = [x5, x6, x7] the two-stage system is observable
  paper_value: true
  compare: {kind: qualitative, criterion: "full-rank observability matrix of the two-stage linearisation with C selecting Vod, Voq, Vdc"}
  notebook: 03_observability
# ---------------------------------------------------------------- UKF (Section IV-C, V-A)
- id: ukf.R
  where: Section V-A
  statement: the measurement noise of y = [x5, x6, x7] is Gaussian with mean 0 and covariance 1e-2 I3
  paper_value: 0.01
  unit: V^2
  compare: {kind: equal}
  notebook: 04_ukf
- id: ukf.sigma_points
  where: Section IV-C, eq. (27)
  statement: the UKF uses 2n+1 sigma points with equal weights 1/(2n+1), spread by sqrt(n P)
  paper_value: 2n+1 equal weights
  compare: {kind: qualitative, criterion: "the filter's sigma-point set has 2n+1 points and equal mean weights (15 for the 7-state system), checked on the filter object"}
  notebook: 04_ukf
- id: ukf.euler
  where: Section IV-C, eq. (25)
  statement: the filter's transition is the forward-Euler step F(x, u) = x + f_hat(x, u) dt of the identified model
  paper_value: forward Euler
  compare: {kind: qualitative, criterion: "the filter's state transition is one Euler step of the identified FeatureModel at dt"}
  notebook: 04_ukf
- id: ukf.tracks_single_stage
  where: Fig. 4, Section V-A
  statement: the UKF on the identified model tracks every state of the single-stage system from noisy y = [x5, x6, x7]
  paper_value: true
  compare: {kind: qualitative, criterion: "after the burn-in every state's RMSE is below 5 % of its range, and the run-averaged NEES is inside its 95 % bounds at 90 % of the steps or more, shown in the figure; judged over the chapter's seeds on the paper's stream (PMU samples interpolated to dt), the other streams recorded as alternatives"}
  notebook: 04_ukf
# ---------------------------------------------------------------- sparsity sweep
- id: gamma.set
  where: Section V-B
  statement: the sparsity parameter is varied over gamma = [8, 15, 20, 25, 30]; the text also discusses 5 and 10
  paper_value: [5, 8, 10, 15, 20, 25, 30]
  compare: {kind: equal}
  notebook: 05_sparsity_sweep
- id: gamma.system
  where: Section V-B
  statement: the sparsity sweep is run on the two-stage PV system
  paper_value: two_stage
  compare: {kind: equal}
  notebook: 05_sparsity_sweep
- id: gamma.support_grows
  where: Section V-B
  statement: a larger gamma gives more nonzero elements in Xi (a smaller one, a sparser Xi)
  paper_value: true
  compare: {kind: qualitative, criterion: "the number of nonzero entries of Xi does not decrease with gamma over the swept set and grows over it"}
  notebook: 05_sparsity_sweep
- id: gamma.best
  where: Section V-B, Fig. 5
  statement: gamma = 8 or 10 gives the lowest DSE normalised error
  paper_value: [8, 10]
  compare: {kind: qualitative, criterion: "the gamma with the lowest mean normalised error over seeds is 8 or 10 (recorded value: that gamma)"}
  notebook: 05_sparsity_sweep
- id: gamma.five_removes_terms
  where: Section V-B, Fig. 5
  statement: gamma = 5 removes crucial elements of the model and the normalised error increases markedly
  paper_value: true
  compare: {kind: qualitative, criterion: "on the paper's stream (PMU interpolated), the gamma = 5 models miss terms of the physical model on average, and on every seed their normalised error is above that of the measured best gamma (the lowest mean error over the seeds, gamma = 5 left out), paired on the same records"}
  notebook: 05_sparsity_sweep
# ---------------------------------------------------------------- noise sweep
- id: noise.sigma_set
  where: Section V-C
  statement: process noise with covariance Q = sigma I7, sigma in {0.001, 0.01, 0.1, 1}, on the single-stage system
  paper_value: [0.001, 0.01, 0.1, 1]
  compare: {kind: equal}
  notebook: 06_noise_sweep
- id: noise.error_grows
  where: Section V-C, Fig. 6
  statement: the normalised error grows with the process-noise intensity sigma
  paper_value: true
  compare: {kind: qualitative, criterion: "the Monte-Carlo mean normalised error increases from each sigma to the next"}
  notebook: 06_noise_sweep
- id: noise.max_error
  where: Section V-C, Fig. 6
  statement: the normalised error reaches at most 0.004, in the worst case (sigma = 1)
  paper_value: 0.004
  compare: {kind: at_most}
  notebook: 06_noise_sweep
# ---------------------------------------------------------------- grid-resistance change
- id: rg.step
  where: Section V-D
  statement: "the grid resistance Rg steps at t = 20 s from 3.5 ohm to 2.90 ohm (value: [Rg before in ohm, Rg after in ohm, time in s])"
  paper_value: [3.5, 2.9, 20.0]
  compare: {kind: equal}
  notebook: 07_parameter_change
- id: rg.window
  where: Section V-D
  statement: data collection, re-identification and model update take place within [20, 20.5] s
  paper_value: [20.0, 20.5]
  unit: s
  compare: {kind: equal}
  notebook: 07_parameter_change
- id: rg.physics_error
  where: Section V-D, Fig. 7
  statement: the physics-based UKF, unaware of the Rg change, has a normalised estimation error of 20.47
  paper_value: 20.47
  compare: {kind: relative, tol: 0.1}
  notebook: 07_parameter_change
- id: rg.datadriven_error
  where: Section V-D, Fig. 7
  statement: the data-driven UKF with online re-identification has a normalised estimation error of 0.15
  paper_value: 0.15
  compare: {kind: relative, tol: 0.1}
  notebook: 07_parameter_change
- id: rg.physics_fails_to_track
  where: Section V-D, Fig. 7
  statement: the physics-based DSE does not track the true states after the Rg change unless its model is recalibrated
  paper_value: true
  compare: {kind: qualitative, criterion: "after re-identification (from 20.5 s) the stale physics filter's normalised error is more than 2 times the data-driven one's, shown on the two-stage system"}
  notebook: 07_parameter_change
- id: rg.datadriven_tracks
  where: Section V-D, Fig. 7
  statement: after re-identification in [20, 20.5] s the data-driven DSE continues to track the true states with the updated model
  paper_value: true
  compare: {kind: qualitative, criterion: "after 20.5 s the data-driven filter's normalised error is at most 2 times its error before the step, and the re-identified model's Rg and Lg are within 5 % of the new plant's"}
  notebook: 07_parameter_change
# ---------------------------------------------------------------- microgrid
- id: mg.units
  where: Section V-E, Fig. 8
  statement: "the microgrid has seven PV units: three single-stage and four two-stage (value: [single-stage count, two-stage count])"
  paper_value: [3, 4]
  compare: {kind: equal}
  notebook: 08_microgrid
- id: mg.failure_tracking
  where: Section V-E-1, Fig. 9
  statement: after the first PV unit is disconnected, the data-driven DSE tracks the states of the remaining units
  paper_value: true
  compare: {kind: qualitative, criterion: "each remaining unit's normalised error after the disconnection (from its settling time on) is at most 2 times its error before it (no divergence), shown in the figure"}
  notebook: 08_microgrid
- id: mg.sag
  where: Section V-E-2
  statement: "the grid voltage drops by 20 %, from 800 V to 640 V, at t = 8 s (value: [before in V, after in V, time in s])"
  paper_value: [800.0, 640.0, 8.0]
  compare: {kind: equal}
  notebook: 08_microgrid
- id: mg.sag_tracking
  where: Section V-E-2, Figs. 10-11
  statement: through the under-voltage the data-driven DSE tracks the currents of the first and sixth PV units
  paper_value: true
  compare: {kind: qualitative, criterion: "the normalised current error of units 1 and 6 after the sag (from its settling time on) is at most 2 times their error before it"}
  notebook: 08_microgrid
# ---------------------------------------------------------------- Table I: identification methods
# The paper's Table I marks each method with a check (true) or a cross (false). Chapter 09
# decides the two columns a measurement can decide, with the rules of
# pvdse_helpers/methods/verdicts.py, and records the measured property (true/false):
# reproduced when it equals the paper's mark. The prior-knowledge column is a property of a
# method, judged in the chapter's text, not measured; the Neural Network and Genetic
# Algorithm rows are not compared.
- id: table_methods.dmd.linearization_independent
  where: Table I
  statement: "DMD is not linearization-independent (measured with DMD with control: over a 20 % grid sag the filter's error grows more than twice as much as the physics model's, mean over the event records, on either plant)"
  paper_value: false
  compare: {kind: equal}
  notebook: 09_methods
- id: table_methods.dmd.adaptable
  where: Table I
  statement: "DMD is not adaptable for model variation (measured with DMD with control: re-identified on the 0.5 s after the Rg step, the filter's error after the window over its error before the step is more than twice the same ratio of the physics model told the new Rg, mean over the event records, or the re-identification takes longer than the window)"
  paper_value: false
  compare: {kind: equal}
  notebook: 09_methods
- id: table_methods.koopman.linearization_independent
  where: Table I
  statement: "Koopman theory is linearization-independent (measured with EDMD with control on a degree-2 polynomial dictionary, mapped back to x: over a 20 % grid sag the filter's error grows at most twice as much as the physics model's, mean over the event records, on both plants)"
  paper_value: true
  compare: {kind: equal}
  notebook: 09_methods
- id: table_methods.koopman.adaptable
  where: Table I
  statement: "Koopman theory is not adaptable for model variation (measured with EDMD with control: re-identified on the 0.5 s after the Rg step, the filter's error after the window over its error before the step is more than twice the same ratio of the physics model told the new Rg, mean over the event records, or the re-identification takes longer than the window)"
  paper_value: false
  compare: {kind: equal}
  notebook: 09_methods
- id: table_methods.least_squares.linearization_independent
  where: Table I
  statement: "least-squares parameter identification is linearization-independent (measured with the physics model's structure, its coefficients fitted by least squares: over a 20 % grid sag the filter's error grows at most twice as much as the physics model's, mean over the event records, on both plants)"
  paper_value: true
  compare: {kind: equal}
  notebook: 09_methods
- id: table_methods.least_squares.adaptable
  where: Table I
  statement: "least-squares parameter identification is adaptable for model variation (measured with the physics model's structure, its coefficients re-fitted by least squares on the 0.5 s after the Rg step: the filter's error after the window, over its error before the step, is at most twice the same ratio of the physics model told the new Rg, mean over the event records, on both plants, and the re-fit is shorter than the window; a black-box linear least-squares model is shown beside it)"
  paper_value: true
  compare: {kind: equal}
  notebook: 09_methods
- id: table_methods.sparse_regression.linearization_independent
  where: Table I
  statement: "sparse regression is linearization-independent (measured with the book's Algorithm 1: over a 20 % grid sag the filter's error grows at most twice as much as the physics model's, mean over the event records, on both plants)"
  paper_value: true
  compare: {kind: equal}
  notebook: 09_methods
- id: table_methods.sparse_regression.adaptable
  where: Table I
  statement: "sparse regression is adaptable for model variation (measured with the book's Algorithm 1: re-identified on the 0.5 s after the Rg step, the filter's error after the window over its error before the step is at most twice the same ratio of the physics model told the new Rg, mean over the event records, on both plants, and the re-identification is shorter than the window)"
  paper_value: true
  compare: {kind: equal}
  notebook: 09_methods
# ---------------------------------------------------------------- real time
# The paper says the estimator updates its model "in close to real time" (Sections I-A and
# V-D) and suits "large-scale power grids" (Sections V-A and VI); it measures neither. Chapter 09
# measures them on the machine it runs on, stated in each record's note. Real-time factor:
# filter steps per second divided by 1/dt (at least 1: the filter keeps pace with the
# sampled plant).
- id: rt.filter_one_unit
  where: Section I-A, Section V-A
  statement: the data-driven UKF of one single-stage unit runs in real time on one core (real-time factor at least 1)
  paper_value: 1.0
  compare: {kind: at_least}
  notebook: 09_methods
- id: rt.filter_microgrid
  where: Section V-E
  statement: the seven local filters of the microgrid, one after another on one core, run in real time (real-time factor at least 1)
  paper_value: 1.0
  compare: {kind: at_least}
  notebook: 09_methods
- id: rt.reidentification
  where: Section V-D
  statement: "data collection, re-training and model update fit in the 0.5 s after the Rg change (value: the re-training time on a 0.5 s window, at most the window; beside it, the sentence read strictly: the time after the change at which the new model is ready, collection included)"
  paper_value: 0.5
  unit: s
  compare: {kind: at_most}
  notebook: 09_methods
- id: rt.units_per_core
  where: Section V-A, Section VI
  statement: "the estimator is fit for large-scale grids (value: the largest number of units of the microgrid's mix one core estimates in real time; at least the paper's own seven units, chosen here as the least a large-scale claim needs)"
  paper_value: 7
  compare: {kind: at_least}
  notebook: 09_methods
