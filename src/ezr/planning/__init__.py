"""The paper's Section II: the walking pattern from the ZMP equations, numpy and numba only.

:mod:`~ezr.planning.derivation` (sympy) generates :mod:`~ezr.planning._generated`, which
:mod:`~ezr.planning.dynamics` compiles; :mod:`~ezr.planning.single_support` integrates
and solves single supports, :mod:`~ezr.planning.double_support` joins them,
:mod:`~ezr.planning.swing` moves the swing foot, :mod:`~ezr.planning.footsteps` lays out
the steps and :mod:`~ezr.planning.planner` samples the whole walk.
"""
