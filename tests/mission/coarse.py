"""Scoring settings for mission tests that assert behaviour, not the map's error to 1 %.

The default evaluation grid scores every water node of the lake (13,764) and the uncertainty
every 20 samples; tests of levels, orderings and events run on a stride of it (~1600 nodes, which
reads NMSE a few per cent high) and skip the uncertainty, at a fraction of the cost.
"""

#: TrialConfig keywords: the coarse grid and the uncertainty scored once a million samples.
COARSE = {"eval_max_nodes": 1600, "uncertainty_every": 10**6}
