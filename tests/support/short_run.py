"""The short served run the gate's end-to-end tests share: MuJoCo, population 10, four
generations, seed 4 (it makes candidates validated at 0.25 and 0.3 within a minute)."""

#: The run file; a test appends its own ``[[gate.stages]]`` or other keys of ``[gate]``.
SHORT_RUN = """
[run]
population = 10
generations = 4
engine = "mujoco"
seed = 4
[sim]
episode_s = 2.5
[gate]
threshold = 50.0
trials = 3
elites = 0               # the gate's tests judge generation bests (elites: test_evolver)
"""
#: The gate speeds and ramp both tests of the ramp use.
RAMP_GATE = """validator_workers = 0
max_speed = 0.5
speeds = [0.25, 0.3, 0.5, 1.0]
ramp = [0.25, 0.3, 0.5, 1.0]
"""
