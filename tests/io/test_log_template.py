"""Uncompressed logs made from the image of a layout written before (``auvctl.io.log.SignalTemplate``): each is
the log built whole from its own result (``write_signals`` into a new file, its root attributes by h5py's
high-level ``attrs[name] = value``, which ``write_attrs``'s low-level calls stand in for), object for object,
attribute for attribute (HDF5 type and character set), sample for sample, whatever was written before it in the
process."""

from __future__ import annotations

import dataclasses

import h5py
import numpy as np
import pytest

import auvctl
from auvctl.core.outcome import Reason, Status
from auvctl.io.log import SignalTemplate, log_image, read_log, root_attributes, write_log, write_signals
from auvctl.result import SimulationResult
from tests.conftest import synthetic


@pytest.fixture(scope="module")
def case2() -> SimulationResult:
    from tests.paths import SCENARIOS

    return auvctl.simulate(auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", ["duration=30"]))


def perturbed(result: SimulationResult, seed: int) -> SimulationResult:
    """``result`` with every sample and the attributes changed, its layout (groups, names, dtypes, units) kept."""
    rng = np.random.default_rng(seed)
    signals = {g: {n: (d + rng.integers(1, 3, d.shape).astype(d.dtype)) if d.dtype.kind in "iub"
                   else d * rng.uniform(0.5, 1.5, d.shape) for n, d in s.items()} for g, s in result.signals.items()}
    return dataclasses.replace(result, time=result.time + 1e-3 * seed, signals=signals,
                               scenario_name=f"{result.scenario_name}-{seed}", message=f"run {seed}" * seed,
                               stats={**result.stats, "n_steps": 7 * seed})


def everything(path) -> dict:
    """Every object of the file: a group's members in order, a dataset's HDF5 type, shape, storage, samples and
    attributes (with their HDF5 types; the scale attached to each dimension), the root's attributes."""

    def kind(t) -> tuple:
        return (t.dtype.str, t.get_class(), t.get_size(), t.is_variable_str(), t.get_cset()) \
            if t.get_class() == h5py.h5t.STRING else (t.dtype.str, t.get_class(), t.get_size())

    def attrs(item) -> dict:
        return {k: (kind(item.attrs.get_id(k).get_type()), item.attrs.get_id(k).get_space().get_simple_extent_type(),
                    type(item.attrs[k]).__name__, str(item.attrs[k]))
                for k in item.attrs if k not in ("DIMENSION_LIST", "REFERENCE_LIST")}

    with h5py.File(path, "r") as f:
        out: dict = {"/": (list(f), attrs(f))}

        def visit(name, item):
            if isinstance(item, h5py.Group):
                out[name] = (list(item), attrs(item))
            else:
                out[name] = (item.id.get_type().dtype.str, item.shape, item.id.get_create_plist().get_layout(),
                             item[()].tobytes(), attrs(item), [d[0].name for d in item.dims if len(d)],
                             item.is_scale)

        f.visititems(visit)
    return out


def whole(result: SimulationResult, path, metrics: dict, transient: float | None = 20.0) -> None:
    """``result``'s log built in one file by h5py's high-level calls, as a log of no template would be."""
    with h5py.File(path, "w", track_order=True) as f:
        write_signals(f, result, {})
        for name, value in root_attributes(result, metrics, transient).items():
            f.attrs[name] = value


def test_a_log_from_the_template_is_the_log_built_whole(case2, tmp_path):
    """Every kind of root attribute value: text (empty, not ASCII), a float, NaN (no failure time, no transient),
    an integer transient (stored as an integer, as h5py stores it)."""
    SignalTemplate.last = SignalTemplate.seen = None
    transients = (20.0, None, 20, 7.5)
    for seed in (0, 1, 2, 3):  # the first is built whole, the second makes the template, the others are made from it
        result = case2 if seed == 0 else perturbed(case2, seed)
        if seed == 2:
            result = dataclasses.replace(result, status=Status.FAILED, reason=Reason.DIVERGED, failure_time=12.25,
                                         message="tracking lost ✓ après 12 s")
        metrics = {"pos_err_max": float(seed), "other": -1.5 * seed}
        write_log(result, tmp_path / f"t{seed}.h5", metrics, transients[seed])
        whole(result, tmp_path / f"w{seed}.h5", metrics, transients[seed])
        assert everything(tmp_path / f"t{seed}.h5") == everything(tmp_path / f"w{seed}.h5"), seed
        back = read_log(tmp_path / f"t{seed}.h5")
        np.testing.assert_array_equal(back["plant/x"], result["plant/x"])
        assert back.message == result.message
    assert SignalTemplate.last is not None and SignalTemplate.last.key == SignalTemplate.key_of(case2)


def test_the_attributes_are_those_of_h5pys_high_level_calls_byte_for_byte(case2):
    """A log from its layout's image is the file that image makes with its attributes set by h5py's ``attrs[name] =
    value`` (what ``write_attrs``'s low-level calls replace), byte for byte."""
    SignalTemplate.last = SignalTemplate.seen = None
    result = dataclasses.replace(perturbed(case2, 4), message="ünïcode ✓")
    metrics = {"pos_err_max": 1.25, "nan": float("nan")}
    for _ in range(2):  # the first built whole, the second makes the template
        log_image(result, metrics, 20)
    template = SignalTemplate.last
    assert template is not None
    fapl = h5py.h5p.create(h5py.h5p.FILE_ACCESS)
    fapl.set_fapl_core(backing_store=False)
    fapl.set_file_image(template.image)
    with h5py.File(h5py.h5f.open(b"high-level", h5py.h5f.ACC_RDWR, fapl=fapl)) as f:
        for name, value in root_attributes(result, metrics, 20).items():
            f.attrs[name] = value
        f.flush()
        theirs = bytearray(f.id.get_file_image())
    template.fill(theirs, result)
    assert bytes(log_image(result, metrics, 20)) == bytes(theirs)


def test_another_layout_makes_its_own_template(case2, tmp_path):
    """Other signals, other dtypes (int8), another number of samples, then the first layout again: three logs of
    each (built whole, the template made, from the template)."""
    short = dataclasses.replace(case2, time=case2.time[:50],
                                signals={g: {n: d[:50] for n, d in s.items()} for g, s in case2.signals.items()})
    layouts = [case2, synthetic(np.linspace(0.0, 1.0, 20)), short, perturbed(case2, 3)]
    for k, result in enumerate(r for layout in layouts for r in (layout, perturbed(layout, 5), perturbed(layout, 6))):
        write_log(result, tmp_path / f"t{k}.h5", {}, 20.0)
        whole(result, tmp_path / f"w{k}.h5", {})
        assert everything(tmp_path / f"t{k}.h5") == everything(tmp_path / f"w{k}.h5"), k


def test_logs_built_in_threads_at_once_are_each_their_own(case2, tmp_path):
    """Each log is built in a file of its own in memory: threads writing logs at once (every path: whole, the
    template made, from the template) neither collide nor mix their samples."""
    from concurrent.futures import ThreadPoolExecutor

    SignalTemplate.last = SignalTemplate.seen = None
    results = [perturbed(case2, seed) for seed in range(1, 13)]
    with ThreadPoolExecutor(4) as pool:
        list(pool.map(lambda k: write_log(results[k], tmp_path / f"t{k}.h5", {}, 20.0), range(len(results))))
    for k, result in enumerate(results):
        np.testing.assert_array_equal(read_log(tmp_path / f"t{k}.h5")["plant/x"], result["plant/x"])
