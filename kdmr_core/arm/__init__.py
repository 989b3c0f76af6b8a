"""The 5-DOF arm of KDMR-1 in the loop, one concept a module.

* :mod:`~kdmr_core.arm.params`: Table 1 and the nominal bent posture;
* :mod:`~kdmr_core.arm.model`: kinematics and dynamics, eq. (4)-(8);
* :mod:`~kdmr_core.arm.settings`: the scenario's ``arm`` section (gains, motors, rate);
* :mod:`~kdmr_core.arm.cct`: the CCT controller, eq. (9)-(12), and the voltages of eq. (17);
* :mod:`~kdmr_core.arm.zmp`: the whole-system ZMP;
* :mod:`~kdmr_core.arm.trajectory`: from the pendulum models to the end-effector trajectory;
* :mod:`~kdmr_core.arm.loop`: the loop, readable numpy reference;
* :mod:`~kdmr_core.arm.kernel_math`, :mod:`~kdmr_core.arm.kernel_control`,
  :mod:`~kdmr_core.arm.kernel_loop`: the compiled twins;
* :mod:`~kdmr_core.arm.metrics`: the ``arm.*`` metrics;
* :mod:`~kdmr_core.arm.run`: one arm run, from the axes' motion to series and metrics.
"""
