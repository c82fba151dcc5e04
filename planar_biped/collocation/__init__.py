"""Direct collocation of the full hybrid model: the parametrization-free optimum (issue 32).

The same hybrid model, objective (eq. 6) and constraints as the Bézier gait NLPs
(:mod:`planar_biped.gaits`), transcribed in time by Hermite–Simpson collocation with free
torques: walking as [stance + impact] (:mod:`.walking`), running as [stance ending at F_z = 0,
flight + touchdown] (:mod:`.running`). With theta_dot > 0 its optimum bounds every Bézier
degree from below. Entry point: :func:`planar_biped.collocation.optimize.optimize_collocation`
(``planar-biped optimize GAIT --method collocation``).
"""
