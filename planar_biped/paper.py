"""The seed paper's published numbers, the targets every comparison in the package is made to.

Römer, Bauer and Fidlin, *Transition from walking to running of a bipedal robot to optimize
energy efficiency* (citation in ``CITATION.cff`` and the README): Table 1 at 2 m/s, and the
walk-to-run transition of Fig. 3a.
"""

from __future__ import annotations

PAPER = "Römer, Bauer, Fidlin"
PAPER_TRANSITION_SPEED = 2.05  # [m/s] Fig. 3a: running becomes cheaper than walking
PAPER_SPEED = 2.0  # [m/s] the speed of Table 1

# Table 1 (2 m/s). Its u_max is the peak *hip* torque [N m] ("In Tab. 1 the maximum hip
# torques u_max ... are listed"): here u_max_hip; the paper gives no peak over all joints.
PAPER_TABLE1 = {
    "walking": {
        "cot": 0.1421,
        "w_stat": 0.0577,
        "w_imp": 0.0129,
        "delta": 0.9443,
        "u_max_hip": 666.0,
        "step_length": 0.55,
        "step_frequency": 3.7,
    },
    "running": {
        "cot": 0.1421,
        "w_stat": 0.0279,
        "w_imp": 0.0282,
        "delta": 0.9836,
        "u_max_hip": 248.0,
        "step_length": 0.47,
        "step_frequency": 4.3,
    },
}
