"""The FMI 2.0 co-simulation FMU of the generated controller, checked with FMPy."""

import re
import subprocess
import zipfile

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")  # a test dependency: the [test] extra installs it
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from hovercraft_codegen.cli import main  # noqa: E402
from hovercraft_codegen.interop.fmu import write_fmu  # noqa: E402
from hovercraft_codegen.layout import (  # noqa: E402
    INVALID_INPUT,
    LAYOUT,
    MEASUREMENT,
    OBSERVER,
    REFERENCE,
)
from hovercraft_codegen.runtime.build import BuildConfig  # noqa: E402
from hovercraft_codegen.simulation.controller import controller_for  # noqa: E402
from hovercraft_codegen.simulation.sim import simulate  # noqa: E402

DURATION = 20.0
INPUTS = MEASUREMENT.element_names()  # the FMU's inputs: p_x, p_y, psi, omega
PSI = MEASUREMENT.offset("psi")


@pytest.fixture(scope="module")
def fmu(design, tmp_path_factory):
    return write_fmu(design, tmp_path_factory.mktemp("fmu") / "hovercraft.fmu").path


def _recorded_inputs(design) -> np.ndarray:
    """The measurements of a nominal flight, with noise, wrapped as a heading sensor does."""
    flight = simulate(design, duration=DURATION)
    y = flight.state[:, LAYOUT.measured] + np.random.default_rng(3).normal(0, 0.01, (len(flight.time),
                                                                                      len(INPUTS)))
    y[:, PSI] = np.remainder(y[:, PSI] + np.pi, 2 * np.pi) - np.pi
    signals = np.zeros(len(flight.time), dtype=[(n, float) for n in ("time", *INPUTS)])
    signals["time"] = flight.time
    for i, name in enumerate(INPUTS):
        signals[name] = y[:, i]
    return signals


def _wrapper_commands(design, signals) -> np.ndarray:
    ctrl = controller_for(design)
    y = np.stack([signals[n] for n in INPUTS], axis=1)
    state = ctrl.init(*MEASUREMENT.split(y[0]))
    out = []
    for t, row in zip(signals["time"][:-1], y[:-1]):
        ref = ctrl.reference(t)
        out.append(ctrl.step(state, *MEASUREMENT.split(row), ref.pd, ref.pd1, ref.pd2, ref.pd3))
    return np.array(out)


def test_validates(fmu):
    assert validate_fmu(str(fmu)) == []
    names = zipfile.ZipFile(fmu).namelist()
    assert "binaries/linux64/hovercraft.so" in names
    assert {"sources/fmu.c", "sources/hovercraft.c", "sources/hovercraft.h",
            "sources/fmi2Functions.h"} <= set(names)
    description = fmpy.read_model_description(str(fmu))
    assert description.coSimulation is not None
    assert float(description.defaultExperiment.stepSize) == pytest.approx(1 / 45, rel=1e-15)
    causality = {v.name: v.causality for v in description.modelVariables}
    assert [n for n, c in causality.items() if c == "input"] == ["p_x", "p_y", "psi", "omega",
                                                                  "valid"]
    assert [n for n, c in causality.items() if c == "output"] == ["T", "tau", "status"]


def test_recorded_inputs_give_the_wrappers_commands(design, fmu):
    signals = _recorded_inputs(design)
    expected = _wrapper_commands(design, signals)
    result = fmpy.simulate_fmu(str(fmu), stop_time=signals["time"][-1], input=signals,
                               step_size=design.loop.period, output_interval=design.loop.period,
                               output=["T", "tau", "status"])
    assert len(result) == len(signals)
    # the output after doStep(t_k) is the command issued at t_k; at t_0, the first command
    got = np.stack([result["T"][1:], result["tau"][1:], result["status"][1:]], axis=1)
    assert np.abs(got - expected).max() <= 1e-12
    assert np.array_equal(got[0], [result["T"][0], result["tau"][0], result["status"][0]])
    assert np.abs(expected[:, 0]).max() > 0.1 and np.any(expected[:, 2] != 0)


@pytest.mark.parametrize("ticks, accepted", [(2.0, True), (2.0 * (1 + 1e-12), True),
                                            (2.0 * (1 + 1e-6), False), (0.5, False),
                                            (0.0, False), (-1.0, False)])
def test_a_step_must_be_a_whole_number_of_ticks(fmu, tmp_path, ticks, accepted):
    slave, vr = _instance(fmu, tmp_path)
    slave.setReal([vr[n] for n in INPUTS], [1.0, -0.2, 0.0, 0.0])
    if accepted:
        slave.doStep(0.0, ticks / 45)
        slave.doStep(2 / 45, 1 / 45)  # the FMU's time is 2 ticks on
    else:
        with pytest.raises(FMICallException):
            slave.doStep(0.0, ticks / 45)
    slave.terminate()
    slave.freeInstance()


def test_a_step_of_two_ticks_is_two_ticks_of_the_wrapper_with_the_inputs_held(design, fmu):
    """FMPy's step 2/rate: inputs set every other tick, held for the next; the outputs after a
    step are the command of its second tick."""
    signals = _recorded_inputs(design)[::2]
    held = np.repeat(signals, 2)
    held["time"] = np.arange(len(held)) * design.loop.period
    expected = _wrapper_commands(design, held)
    result = fmpy.simulate_fmu(str(fmu), stop_time=signals["time"][-1], input=signals,
                               step_size=2 * design.loop.period,
                               output_interval=2 * design.loop.period,
                               output=["T", "tau", "status"])
    got = np.stack([result["T"][1:], result["tau"][1:], result["status"][1:]], axis=1)
    assert len(got) == len(signals) - 1
    assert np.abs(got - expected[1::2][:len(got)]).max() <= 1e-12
    assert np.abs(got - expected[0::2][:len(got)]).max() > 1e-6  # not the first tick's command


def _instance(fmu, tmp_path):
    description = fmpy.read_model_description(str(fmu))
    folder = fmpy.extract(str(fmu), str(tmp_path / "unzipped"))
    slave = fmpy.fmi2.FMU2Slave(guid=description.guid, unzipDirectory=folder,
                                modelIdentifier=description.coSimulation.modelIdentifier)
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave, {v.name: v.valueReference for v in description.modelVariables}


def test_non_finite_input_gives_the_safe_command_and_a_wrong_step_is_refused(fmu, tmp_path):
    slave, vr = _instance(fmu, tmp_path)
    slave.setReal([vr[n] for n in INPUTS], [float("nan"), 0.0, 0.0, 0.0])
    assert slave.getInteger([vr["status"]]) == [INVALID_INPUT]
    assert slave.getReal([vr["T"], vr["tau"]]) == [0.0, 0.0]
    slave.doStep(0.0, 1 / 45)  # not initialised from a NaN: waits for a finite measurement
    slave.setReal([vr[n] for n in INPUTS], [1.0, -0.2, 0.0, 0.0])
    assert slave.getInteger([vr["status"]])[0] & INVALID_INPUT == 0
    with pytest.raises(FMICallException):
        slave.doStep(1 / 45, 1.5 / 45)  # not a whole number of ticks
    slave.terminate()
    slave.freeInstance()


def test_valid_0_steps_without_the_measurement_like_the_wrapper(design, fmu, tmp_path):
    """valid = 0: the controller coasts (the wrapper's step on a NaN measurement); before
    any estimate, the safe command and nothing committed."""
    slave, vr = _instance(fmu, tmp_path)
    y = [0.4, -0.3, 0.2, 0.1]
    slave.setReal([vr[n] for n in INPUTS], y)
    slave.setInteger([vr["valid"]], [0])
    assert slave.getInteger([vr["status"]]) == [INVALID_INPUT]  # no estimate to coast on
    slave.doStep(0.0, design.loop.period)
    slave.setInteger([vr["valid"]], [1])
    slave.doStep(design.loop.period, design.loop.period)  # the observer starts here
    slave.setInteger([vr["valid"]], [0])
    ctrl = controller_for(design)
    state = ctrl.init(*MEASUREMENT.split(np.array(y)))
    ctrl.step(state, *MEASUREMENT.split(np.array(y)), *ctrl.reference(design.loop.period)[:4])
    T, tau, status = ctrl.step(state, [np.nan, np.nan], np.nan, np.nan,
                               *ctrl.reference(2 * design.loop.period)[:4])
    assert slave.getInteger([vr["status"]]) == [status] and status & ctrl.COASTING
    assert slave.getReal([vr["T"], vr["tau"]]) == [T, tau]
    with pytest.raises(FMICallException):
        slave.setInteger([vr["valid"]], [2])
    slave.terminate()
    slave.freeInstance()


def test_locals_are_the_observer_state_and_the_reference(design, fmu, tmp_path):
    slave, vr = _instance(fmu, tmp_path)
    y = np.array([0.4, -0.3, 0.2, 0.1])
    slave.setReal([vr[n] for n in INPUTS], list(y))
    slave.doStep(0.0, design.loop.period)
    ctrl = controller_for(design)
    state = ctrl.init(*MEASUREMENT.split(y))
    ctrl.step(state, *MEASUREMENT.split(y), *ctrl.reference(0.0)[:4])
    assert np.array_equal(slave.getReal([vr[n] for n in OBSERVER.element_names()]), state)
    pd = [vr[n] for n in REFERENCE.element_names()[REFERENCE.slice("pd")]]
    assert np.array_equal(slave.getReal(pd), ctrl.reference(design.loop.period).pd)
    slave.terminate()
    slave.freeInstance()


def test_sources_build_on_their_own(fmu, tmp_path):
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(tmp_path)
    sources = [str(tmp_path / "sources" / n) for n in ("fmu.c", "hovercraft.c")]
    build = BuildConfig()
    subprocess.run([build.compiler, *build.strict, "-fPIC", "-shared", f"-I{tmp_path / 'sources'}",
                    *sources, "-o", str(tmp_path / "built.so"), "-lm"], check=True)
    symbols = subprocess.run(["nm", "-D", "--defined-only", str(tmp_path / "built.so")],
                             capture_output=True, text=True, check=True).stdout
    assert " fmi2DoStep" in symbols and " fmi2Instantiate" in symbols


def test_an_entry_point_off_the_standards_signature_does_not_compile(fmu, tmp_path):
    """fmu.c declares each entry point by the standard's fmi2...TYPE (not through
    fmi2Functions.h, whose name macros it leaves out): the compiler checks every definition
    against the FMI 2.0 signature."""
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(tmp_path)
    source = tmp_path / "sources" / "fmu.c"
    text = source.read_text()
    right = "fmi2Status fmi2Terminate(fmi2Component c) {"
    assert text.count(right) == 1 and '#include "fmi2Functions.h"' not in text
    build = BuildConfig()
    command = [build.compiler, *build.strict, f"-I{tmp_path / 'sources'}", "-c", str(source),
               "-o", str(tmp_path / "fmu.o")]
    assert subprocess.run(command, capture_output=True, text=True).returncode == 0
    source.write_text(text.replace(right, "fmi2Status fmi2Terminate(fmi2Component c, int extra) {"))
    result = subprocess.run(command, capture_output=True, text=True)
    assert result.returncode != 0 and re.search(r"conflicting types for .fmi2Terminate.", result.stderr)


def test_cli_writes_the_fmu(tmp_path, capsys):
    out = tmp_path / "controller.fmu"
    assert main(["fmu", "--out", str(out)]) == 0
    assert "FMI 2.0 co-simulation" in capsys.readouterr().out
    assert validate_fmu(str(out)) == []
    before = out.read_bytes()
    assert main(["fmu", "--out", str(out)]) == 0
    assert out.read_bytes() == before  # deterministic
