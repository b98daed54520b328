"""The FMI fuzz campaign of tests/fmus/test_fuzz.py (issue 15), run in a child process per FMU set so
that a crash is a failed test, not a dead pytest: ``python tests/fuzz_campaign.py SET SEED RUNS``.

Every FMU of the set gets RUNS random sequences of FMI calls: life-cycle calls in any order,
communication points and steps off the FMU's time, value references of every variable, of the
wrong type and of none, values finite, huge and not finite, FMU states saved, restored and
serialized, and serialized bytes truncated, altered, random or another FMU's. The child prints one
JSON line: the number of calls and, for the test to require zero, the calls that returned Fatal
(or Pending, Discard), the Errors that logged no message, and the OK reads of a non-finite Real.
"""
from __future__ import annotations

import json
import math
import random
import sys
from collections import Counter
from pathlib import Path

from fmpy.fmi1 import FMICallException

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fmu_support import FMI3_NAMES, NATIVE_NAMES, PYTHONFMU_NAMES, Instance  # noqa: E402

#: The FMU sets the campaign covers, by name (the FMI 3.0 set joins here).
FMU_SETS: dict[str, tuple[str, ...]] = {"pythonfmu": PYTHONFMU_NAMES, "native": NATIVE_NAMES, "fmi3": FMI3_NAMES}
#: FMPy's method names where FMI 3.0 differs (a type's getter is get + the type name).
FMI3_CALLS = {"Real": "Float64", "Integer": "Int32", "getFMUstate": "getFMUState", "setFMUstate": "setFMUState",
              "freeFMUstate": "freeFMUState", "serializeFMUstate": "serializeFMUState",
              "deSerializeFMUstate": "deserializeFMUState"}
CALLS_PER_RUN = 30
REALS = (0.0, 1.0, -2.5, 0.01, 7.3, 1e6, -1e6, 1e308, -1e308, 5e-324, math.nan, math.inf, -math.inf)
STEPS = (0.01, 0.001, 0.2, 0.0, -0.01, 1e-300, 10.0, math.nan, math.inf)
LIFE_CYCLE = ("setupExperiment", "enterInitializationMode", "exitInitializationMode", "terminate", "reset")


class Campaign:
    """Random FMI calls on one FMU, with the counts the test checks."""

    def __init__(self, name: str, rng: random.Random, foreign: bytes) -> None:
        self.name, self.rng, self.foreign = name, rng, foreign
        self.counts: Counter[str] = Counter()

    def call(self, inst: Instance, name: str):
        """FMPy's method ``name`` (FMI 2.0 spelling) of the instance's FMI version."""
        if inst.fmi3:
            for fmi2, fmi3 in FMI3_CALLS.items():
                name = name.replace(fmi2, fmi3)
        return getattr(inst.slave, name)

    def status(self, inst: Instance, call) -> tuple[int, object]:
        """Run one FMI call: (status, result); count what the test forbids."""
        before = len(inst.errors())
        try:
            result, status = call(), 0
        except FMICallException as exc:
            result, status = None, exc.status
        self.counts["calls"] += 1
        self.counts[f"status {status}"] += 1
        if status in (2, 4, 5):
            self.counts["forbidden status"] += 1
        if status == 3 and len(inst.errors()) == before:
            self.counts["error without message"] += 1
        return status, result

    def run(self) -> bytes:
        """One random sequence on a fresh instance; returns a serialized state of it (or b"")."""
        rng = self.rng
        inst = Instance(self.name, rng.choice(("fuzz", "x" * rng.choice((1, 200, 5000)), "%s%n%d")))
        variables = inst.model_description.modelVariables
        n_vars = len(variables)
        states: list[object] = []
        blob = b""
        try:
            if rng.random() < 0.7:  # most runs start initialised, to reach deep into step mode
                if not inst.fmi3:
                    self.status(inst, lambda: inst.slave.setupExperiment(startTime=0.0))
                self.status(inst, inst.slave.enterInitializationMode)
                self.status(inst, inst.slave.exitInitializationMode)
            for _ in range(CALLS_PER_RUN):
                op = rng.random()
                if op < 0.2:
                    self.life_cycle(inst)
                elif op < 0.4:
                    t = rng.choice((inst.time, inst.time, inst.time + 1e-12, inst.time + 0.5, math.nan, -1.0))
                    h = rng.choice(STEPS)
                    status, _ = self.status(inst, lambda: inst.slave.doStep(t, h))
                    if status == 0:
                        inst.time = t + h
                elif op < 0.75:
                    self.values(inst, variables, n_vars)
                else:
                    blob = self.fmu_state(inst, states) or blob
        finally:
            for state in states:
                try:
                    self.call(inst, "freeFMUstate")(state)
                except FMICallException:
                    pass
            inst.slave.freeInstance()
        return blob

    def life_cycle(self, inst: Instance) -> None:
        call = self.rng.choice(LIFE_CYCLE)
        if call == "setupExperiment":  # FMI 3.0: the times go to fmi3EnterInitializationMode
            start = self.rng.choice((0.0, 0.0, 1.5, -1.0, 1e308, math.nan, math.inf))
            stop = self.rng.choice((None, None, start + 1.0, start - 1.0, math.nan))
            setup = inst.slave.enterInitializationMode if inst.fmi3 else inst.slave.setupExperiment
            status, _ = self.status(inst, lambda: setup(startTime=start, stopTime=stop))
            if status == 0:
                inst.time = start
        else:
            status, _ = self.status(inst, getattr(inst.slave, call))
            if call == "reset" and status == 0:
                inst.time = 0.0

    def values(self, inst: Instance, variables, n_vars: int) -> None:
        rng = self.rng
        vr = rng.choice((rng.randrange(n_vars), rng.randrange(n_vars), n_vars, 2**32 - 1, rng.randrange(2**32)))
        kind = rng.choice(("Real", "Real", "Integer", "Boolean", "String"))
        count = rng.choice((1, 1, 3))
        vrs = [vr] + [rng.randrange(n_vars) for _ in range(count - 1)]
        if rng.random() < 0.5:
            getter = self.call(inst, f"get{kind}")
            status, values = self.status(inst, lambda: getter(vrs))
            if status == 0 and kind == "Real":
                self.counts["non-finite OK read"] += sum(not math.isfinite(v) for v in values)
        else:
            value = {"Real": lambda: rng.choice(REALS), "Integer": lambda: rng.choice((0, 1, 2, 3, -1, 2**31 - 1)),
                     "Boolean": lambda: rng.choice((True, False)), "String": lambda: "x"}[kind]
            setter = self.call(inst, f"set{kind}")
            self.status(inst, lambda: setter(vrs, [value() for _ in vrs]))

    def fmu_state(self, inst: Instance, states: list) -> bytes:
        rng = self.rng
        op = rng.random()
        if op < 0.3 or not states:
            status, state = self.status(inst, self.call(inst, "getFMUstate"))
            if status == 0:
                states.append(state)
            return b""
        if op < 0.5:
            self.status(inst, lambda: self.call(inst, "setFMUstate")(rng.choice(states)))
            return b""
        status, raw = self.status(inst, lambda: self.call(inst, "serializeFMUstate")(rng.choice(states)))
        if status != 0:
            return b""
        blob = bytes(raw)
        damaged = {
            "intact": blob,
            "truncated": blob[: rng.randrange(len(blob))],
            "longer": blob + b"\0",
            "flipped": bytearray(blob),
            "random": bytes(rng.randrange(256) for _ in range(len(blob))),
            "empty": b"",
            "foreign": self.foreign,
        }
        flipped = damaged["flipped"]
        if flipped:
            flipped[rng.randrange(len(flipped))] ^= 1 << rng.randrange(8)
        data = bytes(damaged[rng.choice(tuple(damaged))])
        if not data:
            return blob  # FMPy cannot pass 0 bytes
        status, state = self.status(inst, lambda: self.call(inst, "deSerializeFMUstate")(data))
        if status == 0:
            states.append(state)
            self.status(inst, lambda: self.call(inst, "setFMUstate")(state))
        return blob


def main(argv: list[str]) -> int:
    """``SET SEED RUNS``: print the campaign's counts as one JSON line."""
    fmu_set, seed, runs = argv[0], int(argv[1]), int(argv[2])
    rng = random.Random(seed)
    totals: Counter[str] = Counter()
    foreign = b""
    for name in FMU_SETS[fmu_set]:
        campaign = Campaign(name, rng, foreign)
        for _ in range(runs):
            foreign = campaign.run() or foreign
        totals.update(campaign.counts)
    print(json.dumps(dict(totals)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
