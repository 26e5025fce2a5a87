"""MuJoCo replay of planned motions and the cross-engine dynamics check."""
