"""Chapter 3: the held-out grid (grid), its episodes and summaries (results), the evaluation written to a directory
(evaluation), statistics over seeds (statistics), tables and plots (report), the thesis's findings judged
(findings), the whole campaign (campaign, timings), Drake against Bullet (compare)."""
