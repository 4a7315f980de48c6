"""``redline-fault-matrix``: the default track flown through every fault, one row per scenario.

Each scenario is a real flight: ``simbridge serve`` with the scenario's fault options and
``--truth-out``, ``companion run`` with a flight log, then ``companion replay`` of that log.
The row says how the flight ended (judged on the simulator's truth, not on what the companion
believed), the companion's exit code, the largest distance from the line, whether the vehicle
ever left the companion's fence, and whether the log replays bit for bit.
"""
