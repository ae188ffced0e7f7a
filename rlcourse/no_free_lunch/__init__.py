"""Lecture part 5, no free lunch and inductive bias (lecture 05_no_free_lunch, exercise ex5).

``two_point`` (y = w1·exp(−w2·x) + w3·x² + w4·x + w5: exact two-point fits under strong biases, weak and L1
fits, augmentation, data origins), ``nfl`` (the no-free-lunch theorem by enumerating boolean functions),
``plots`` (the lecture's figures), ``bench``.
"""
