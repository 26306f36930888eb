"""Scoring an episode: D, S_d, P_d (Eq. 2.26-2.29; evaluator), engine-neutral contact statistics
(contact_stats) and the training reward with its optional shaping (reward)."""
