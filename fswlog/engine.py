"""Step-exact replay engine: the digital twin and PI observer (spec §4) and the L1
controller (spec §5) run over arrays of logged inputs, in one pass or in chunks with the
state carried across.

CONTRACT (shared by the replay command, the simulator and the tests; keep it stable):

    state = ReplayState.initial(exp)                  # fresh start (spec §4 "Start")
    result = run(inputs, exp, sample_period_s,
                 controller=False | True,
                 engine="compiled" | "reference",
                 state=None | state)                    # None means ReplayState.initial(exp)
    result.outputs      -> dict[str, np.ndarray]: canonical replay names from
                           fswlog.signals.REPLAY_SIGNALS (without "time_s"); controller
                           outputs only when controller=True
    result.state        -> ReplayState after the last step (pass it to continue)
    result.held_steps   -> int: steps not skipped that used >= 1 held input
    result.skipped_steps-> int: steps skipped (some input had no finite value yet)

    ReplayInputs(spindle_torque_nm, spindle_speed_rpm, axial_force_n,   # float64 [N], may hold NaN
                 spindle_speed_set_rpm=None,   # logged command n_set,k (controller replay)
                 controller_active=None,       # bool/0-1 per step: controller on at step k
                 temperature_set_c=None)       # r_k per step; None -> exp.controller.T_set_c

    controller_schedule(n_steps, sample_period_s, exp, logged_active=None, step_offset=0)
        -> np.ndarray[bool]: spec §6 (logged signal wins; else t_on <= k*T_s < t_off)

A replay cut into chunks gives the same bits as one pass; the compiled and the reference
engines are compared in the tests.
"""
