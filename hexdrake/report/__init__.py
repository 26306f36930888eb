"""The Chapter-3 report: reads the experiment's data and writes `results.md` (`python -m hexdrake.findings`).

thesis       the thesis's Tables 3.1-3.6 as data;
claims       Check, one comparison of two cells, the unit every claim is made of;
primary      the primary family: the thesis's conclusions as claims, declared before any result;
secondary    the other statements of the thesis's tables and text, a family of their own;
statistics   Summary of a cell's replicates, seed scores, the two-sample comparison, Holm;
inference    ratios between cells on the log scale: intervals, one-sided tests, pooling, power;
verdicts     a comparison judged, a claim by intersection-union, a family by Holm, the verdict kinds;
conclusions  the primary family in the report: declared, judged, the power table, a paragraph each;
summary      an evaluation's episodes reduced to replicates and Summaries per cell;
tables       tables.md, summary.json and the plots of an evaluation (EvaluationFiles);
curves       learning curves from the training logs (CMA-ES and PPO);
studies      retention, the winner's curse, first-generation fractions, attribution, sensitivity;
ppo          the PPO section: PPO's claims, its learning curves, its table;
replays      the Meshcat replays of a success and a failure;
engines      the engine comparison: each engine's walk with intervals, each engine against Drake per seed;
transfer     the transfer matrix: the policies trained in Drake, their D retained in the other engines;
courses      the mixed-course section: the switcher's claims, segment times, the estimate's confusion;
document     results.md assembled from all of the above.
"""
