# The book's own results beyond the paper, each written once, in the schema of
# data/paper_claims.yaml (checked by pvdse_helpers.paper.ledger.validate_ledger). Here
# paper_value is the bound or outcome this book states for its own extension; ids are
# prefixed ext.; every claim is recomputed by the chapter named in notebook.
claims:
- id: ext.model.q_power_term
  where: this book, chapter 01
  statement: the book's single-stage DC-link equation carries the q-axis part of the grid-side power at the point of common coupling, -3/(2 Cdc) Ioq*Voq/Vdc, which neither the paper's eq. (4) nor its Table 1 has (a modelling choice of the book, from the power balance (12) of the two-stage section); with the plant carrying it, the library that has the feature gives no more wrong entries (spurious plus missing) than the one without it (their ratio at most 1), on chapter 02's Table 2 set-up (single-pass Algorithm 1, gamma = 15, sensor noise std 0.1; ratio of the means over seeds)
  paper_value: 1.0
  unit: "1"
  compare: {kind: at_most}
  notebook: 01_models
- id: ext.adaptive.corner_ratio
  where: this book, chapter 10
  statement: with measurements at every step (white noise of known variance, so the true R is known), Q 100 times too large and R 100 times too small, the chosen adaptive filter (memory the estimator's default of 1000 updates, records of the chapter's t_estimate) has a state error within 1.5 times that of the filter given the true Q and R (geometric mean over systems, models and seeds)
  paper_value: 1.5
  unit: "1"
  compare: {kind: at_most}
  notebook: 10_noise_statistics
- id: ext.adaptive.beats_fixed
  where: this book, chapter 10
  statement: with measurements at every step, over every mis-specified pair of Q and R factors, the chosen adaptive filter (memory the estimator's default of 1000 updates, records of the chapter's t_estimate) has a smaller error ratio to the true-Q/R filter than the fixed filter (geometric mean)
  paper_value: true
  compare: {kind: qualitative, criterion: "geometric mean of the error ratio to the true-Q/R filter, over all factor pairs but (1, 1), systems, models and seeds: adaptive below fixed by more than 1 % (within 1 % a tie)"}
  notebook: 10_noise_statistics
- id: ext.adaptive.nees_closer
  where: this book, chapter 10
  statement: started from mis-specified Q and R, the chosen adaptive filter's NEES is within a factor 2 of consistent and nearer consistent than the fixed filter's
  paper_value: true
  compare: {kind: qualitative, criterion: "10 ** mean |log10(NEES / n)| over the mis-specified filters (the typical factor off consistency): adaptive at most 2 and below fixed"}
  notebook: 10_noise_statistics
- id: ext.adaptive.R_converges
  where: this book, chapter 10
  statement: the chosen adaptive filter's R settles within a factor 2 of the true R in at most 0.1 s (median over every filter started from a wrong R, a filter that never settles within its record counting as never)
  paper_value: 0.1
  unit: s
  compare: {kind: at_most}
  notebook: 10_noise_statistics
- id: ext.robust.huber_beats_plain
  where: this book, chapter 10
  statement: under outlier bursts (5 % of samples, 10-50 sigma off) the Huber-type update's state error is below the plain update's (mean ratio below 1)
  paper_value: 1.0
  unit: "1"
  compare: {kind: at_most}
  notebook: 10_noise_statistics
- id: ext.robust.gate_beats_plain
  where: this book, chapter 10
  statement: under outlier bursts (5 % of samples, 10-50 sigma off) the gated update's state error is below the plain update's (mean ratio below 1)
  paper_value: 1.0
  unit: "1"
  compare: {kind: at_most}
  notebook: 10_noise_statistics
- id: ext.health.long_gap_flagged
  where: this book, chapter 10
  statement: a measurement gap longer than the health verdict's max_gap_s fails the verdict
  paper_value: true
  compare: {kind: equal}
  notebook: 10_noise_statistics
- id: ext.microgrid.adaptive_beats_fixed
  where: this book, chapter 10
  statement: in the seven-unit microgrid with R 100 times too large, the local filters with R adapted have a smaller error than those with R fixed (mean ratio to the true-R filters)
  paper_value: true
  compare: {kind: qualitative, criterion: "mean over the seven units of the error ratio to the true-R filter: adapted below fixed"}
  notebook: 10_noise_statistics
- id: ext.record.sample_support
  where: this book, chapter 11
  statement: on the sample record (a plant no other chapter uses, sensor noise of std 0.1 on every state), the chapter's identification of the record's first part finds the plant's support, every kept entry within 5 % of the plant's
  paper_value: true
  compare: {kind: qualitative, criterion: "the identified Xi against the sample plant's, entry by entry at 5 % (compare_summary): no missing, spurious or off entry"}
  notebook: 11_own_record
- id: ext.record.unmeasured_tracked
  where: this book, chapter 11
  statement: on the sample record's held-out part, the filter on the identified model estimates every unmeasured state with an RMSE against the record, relative to that state's range in the record, of at most 0.05 (the worst state)
  paper_value: 0.05
  unit: "1"
  compare: {kind: at_most}
  notebook: 11_own_record
