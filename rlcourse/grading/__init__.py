"""The grading engine: student code in a jail (``jail``, ``sandbox``, ``forkserver``, ``worker``), plain data over
``wire``, checks and their engine (``checks``, ``engine``, ``report``), harnesses of the learning checks
(``harness_exN``, ``probes``), a class at once (``batch``) and nbgrader's autograde (``nbgrader_autograde``).
"""
