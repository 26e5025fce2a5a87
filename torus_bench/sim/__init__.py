"""Layer 4, physics checks of a plan: MuJoCo replay (feedforward + tracking, loop closed by
an equality constraint), the reference signal it tracks, and cross-engine inverse dynamics.

Belongs here: anything that runs a simulator on a planned trajectory. May import: planning,
paths, model, foundation modules. Figures and recordings of a replay are report/'s.
"""
