"""Lecture part 2, loss function and semi-gradient (lecture 02_semi_gradient, exercise ex2).

``gradients`` (TD error, semi- and full gradients, StopGradient in torch), ``tabular_limit`` (semi-gradient =
SARSA in the tabular limit), ``finite_mdp`` (finite MDPs from tables and their expected-update problem),
``asplit`` (A-split and the A-presplit), ``baird`` (Baird's counterexample), ``plots`` (the lecture's figures),
``bench``.
"""
