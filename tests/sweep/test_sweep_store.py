"""Design keys and the SQLite store."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from featherstar.feather import FeatherParams, SimulationOptions
from featherstar.hydro import AIR, WATER, ConstantDrag, Medium, TableDrag
from featherstar.hydro.drag import DragModel
from featherstar.stroke import ServoModel, Stroke
from featherstar.design import key as keys_mod
from featherstar.design.key import design_key
from featherstar.sweep import ResultStore

F = FeatherParams.from_mm(40, 120, elements=4)
S = Stroke.from_deg(0.1, 0.5, 0.0)
O = SimulationOptions(cycles=2)


def test_key_is_deterministic_and_sees_every_input(monkeypatch):
    base = design_key(F, S, O)
    assert base == design_key(FeatherParams.from_mm(40, 120, elements=4), Stroke.from_deg(0.1, 0.5, 0.0),
                              SimulationOptions(cycles=2))
    assert len(base) == 64 and int(base, 16) >= 0
    # The default drag (None) and FlatPlateDrag explicitly are the same simulation, so the same key.
    from featherstar.hydro import FlatPlateDrag
    assert design_key(F, S, dataclasses.replace(O, drag=FlatPlateDrag())) == base
    variants = [
        (dataclasses.replace(F, width=0.041), S, O),
        (dataclasses.replace(F, youngs_modulus=1.1e9), S, O),
        (dataclasses.replace(F, elements=5), S, O),
        (F, dataclasses.replace(S, hold=0.5), O),
        (F, dataclasses.replace(S, shape="linear"), O),
        (F, S, dataclasses.replace(O, cycles=3)),
        (F, S, dataclasses.replace(O, medium=AIR)),
        (F, S, dataclasses.replace(O, drag=ConstantDrag(2.0, 0.0))),
        (F, S, dataclasses.replace(O, drag=ConstantDrag(2.0, 0.1))),
        (F, S, dataclasses.replace(O, servo=ServoModel())),
        (F, S, dataclasses.replace(O, added_mass=False)),
    ]
    keys = {design_key(*v) for v in variants}
    assert base not in keys and len(keys) == len(variants)
    monkeypatch.setattr(keys_mod, "MODEL_VERSION", "feather-chain-999")
    assert design_key(F, S, O) != base, "the model version must be part of the key"


def _row(key: str, thrust: float, status: str = "ok") -> dict:
    return dict(key=key, model_version="v", params={"width_mm": 40.0}, status=status, mean_thrust=thrust,
                periodic=True, peak_force=0.3, peak_thrust=0.2, servo_power=0.01, peak_torque=0.05, reach=1.0,
                cycle_mean_thrust=np.array([0.5 * thrust, thrust]))


def test_store_round_trip_and_reopen(tmp_path):
    path = tmp_path / "s" / "store.sqlite"
    with ResultStore(path) as store:
        store.put_many([_row("a", 0.01), _row("b", 0.02), _row("c", math.nan, "diverged")])
        assert len(store) == 3
    with ResultStore(path) as store:  # a new process would see the same
        assert store.existing(["a", "x", "c"]) == {"a", "c"}
        rows = store.get_many(["b", "c", "zz"])
        assert set(rows) == {"b", "c"}
        assert rows["b"]["mean_thrust"] == 0.02 and rows["b"]["params"] == {"width_mm": 40.0}
        np.testing.assert_array_equal(rows["b"]["cycle_mean_thrust"], [0.01, 0.02])
        assert rows["c"]["status"] == "diverged" and math.isnan(rows["c"]["mean_thrust"])
        assert store.integrity_ok()


def test_store_queries_in_batches(tmp_path):
    # More keys than one SQL query takes (QUERY_BATCH = 500).
    with ResultStore(tmp_path / "store.sqlite") as store:
        store.put_many([_row(f"k{i}", i * 1e-3) for i in range(1200)])
        asked = [f"k{i}" for i in range(0, 2400, 2)]
        assert store.existing(asked) == {f"k{i}" for i in range(0, 1200, 2)}
        assert len(store.get_many(asked)) == 600


def test_store_refuses_other_schema(tmp_path):
    path = tmp_path / "store.sqlite"
    with ResultStore(path) as store:
        store._db.execute("UPDATE meta SET value='99' WHERE name='schema_version'")
    with pytest.raises(ValueError, match="schema version 99"):
        ResultStore(path)


# Every field of the simulator's inputs, with a value other than the base's. The sets are checked
# against the dataclasses' fields, so a field added to the simulator later fails this test until
# someone decides (here) that the key sees it.
FEATHER_VARIANTS = {"width": 0.041, "length": 0.121, "thickness": 0.0005, "youngs_modulus": 1.1e9,
                    "density": 950.0, "elements": 5, "damping_time": 0.01, "added_mass_coefficient": 0.9,
                    "drag_scale": 1.2}
STROKE_VARIANTS = {"rise": 0.2, "fall": 0.6, "hold": 0.5, "amplitude": math.radians(30.0), "shape": "linear"}
OPTION_VARIANTS = {"medium": AIR, "drag": ConstantDrag(2.0, 0.0), "cycles": 3, "servo": ServoModel(),
                   "added_mass": False, "samples_per_cycle": 50, "dt_scale": 0.5, "gravity": 9.7,
                   "integrator": "rk4", "inflow": 0.02}
SERVO_VARIANTS = {"no_load_speed": 5.0, "stall_torque": 0.5, "bandwidth": 30.0}
MEDIUM_VARIANTS = {"name": "seawater", "density": 1025.0, "kinematic_viscosity": 1.2e-6}
TABLE = TableDrag((10.0, 1e4), (3.0, 2.0), (0.2, 0.01))
TABLE_VARIANTS = {"abscissa": (10.0, 1e5), "cn": (3.0, 2.1), "ct": (0.2, 0.02), "by": "velocity",
                  "kinematic_viscosity": 1.1e-6}


def _fields(cls) -> set[str]:
    return {f.name for f in dataclasses.fields(cls)}


def test_key_sees_every_field_of_the_simulators_inputs():
    assert set(FEATHER_VARIANTS) == _fields(FeatherParams)
    assert set(STROKE_VARIANTS) == _fields(Stroke)
    assert set(OPTION_VARIANTS) == _fields(SimulationOptions)
    assert set(SERVO_VARIANTS) == _fields(ServoModel)
    assert set(MEDIUM_VARIANTS) == _fields(Medium)
    assert set(TABLE_VARIANTS) == _fields(TableDrag)
    servo_o = dataclasses.replace(O, servo=ServoModel())
    table_o = dataclasses.replace(O, drag=TABLE)
    cases = {"base": (F, S, O), "servo base": (F, S, servo_o), "table base": (F, S, table_o)}
    cases |= {f"feather.{k}": (dataclasses.replace(F, **{k: v}), S, O) for k, v in FEATHER_VARIANTS.items()}
    cases |= {f"stroke.{k}": (F, dataclasses.replace(S, **{k: v}), O) for k, v in STROKE_VARIANTS.items()}
    cases |= {f"options.{k}": (F, S, dataclasses.replace(O, **{k: v})) for k, v in OPTION_VARIANTS.items()
              if k != "servo"}
    cases |= {f"servo.{k}": (F, S, dataclasses.replace(O, servo=dataclasses.replace(ServoModel(), **{k: v})))
              for k, v in SERVO_VARIANTS.items()}
    cases |= {f"medium.{k}": (F, S, dataclasses.replace(O, medium=dataclasses.replace(WATER, **{k: v})))
              for k, v in MEDIUM_VARIANTS.items()}
    cases |= {f"table.{k}": (F, S, dataclasses.replace(O, drag=dataclasses.replace(TABLE, **{k: v})))
              for k, v in TABLE_VARIANTS.items()}
    keys = {name: design_key(*c) for name, c in cases.items()}
    seen: dict[str, str] = {}
    for name, key in keys.items():
        assert key not in seen, f"{name} gives the same key as {seen.get(key)}: a stale result would be served"
        seen[key] = name


def test_row_version_is_part_of_the_row_key(monkeypatch):
    from featherstar.sweep import schema as keys_mod
    from featherstar.sweep.schema import row_key

    base = row_key(F, S, O)
    monkeypatch.setattr(keys_mod, "ROW_VERSION", "sweep-row-999")
    assert row_key(F, S, O) != base, "a new reduction to store rows must not reuse old rows"


def test_a_designs_key_does_not_depend_on_the_row_format(monkeypatch):
    from featherstar.design.key import design_key as pure_key
    from featherstar.sweep import schema

    before = pure_key(F, S, O)
    monkeypatch.setattr(schema, "ROW_VERSION", "sweep-row-999")
    assert pure_key(F, S, O) == before


def test_a_drag_model_that_cannot_be_keyed_is_refused():
    class Opaque(DragModel):  # not a dataclass: its parameters are invisible to the key
        def kernel_form(self, width, length):
            return ConstantDrag(1.0, 0.0).kernel_form(width, length)

    with pytest.raises(TypeError, match="cannot key a Opaque"):
        design_key(F, S, dataclasses.replace(O, drag=Opaque()))


@pytest.mark.parametrize("content", [
    b"this is not a database at all" * 100,            # another file where the store should be
    b"SQLite format 3\x00" + b"\x00\xff" * 600,         # an SQLite header and garbage after it
])
def test_damaged_store_is_refused_naming_the_file(tmp_path, content):
    path = tmp_path / "store.sqlite"
    path.write_bytes(content)
    with pytest.raises(ValueError, match="store.sqlite"):
        ResultStore(path)


def test_truncated_store_is_refused_naming_the_file(tmp_path):
    path = tmp_path / "store.sqlite"
    with ResultStore(path) as store:
        store.put_many([_row(f"k{i}", i * 1e-3) for i in range(300)])
        store._db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="store.sqlite"):
        with ResultStore(path) as store:
            store.get_many([f"k{i}" for i in range(300)])


def test_another_sqlite_file_is_refused(tmp_path):
    import sqlite3

    path = tmp_path / "other.sqlite"
    with sqlite3.connect(path) as db:
        db.execute("CREATE TABLE designs (key TEXT PRIMARY KEY, value REAL)")
    before = path.read_bytes()
    with pytest.raises(ValueError, match="not a featherstar result store"):
        ResultStore(path)
    assert path.read_bytes() == before, "another program's database must be left untouched"


def _open_and_read(path: str, results) -> None:
    try:
        with ResultStore(path, timeout=30.0) as store:
            store.existing(["0" * 64])
        results.put("ok")
    except Exception as exc:  # reported to the parent, which names it in the failure
        results.put(repr(exc))


def test_processes_opening_one_new_store_at_once_all_succeed(tmp_path):
    """Six processes create the same new store at the same moment, twelve times over: none sees half a
    schema or an unwaited 'database is locked' (both happened before the schema was one transaction)."""
    import multiprocessing

    ctx = multiprocessing.get_context("spawn" if multiprocessing.get_start_method() != "fork" else "fork")
    failures = []
    for trial in range(12):
        path = str(tmp_path / f"new{trial}.sqlite")
        results = ctx.Queue()
        procs = [ctx.Process(target=_open_and_read, args=(path, results)) for _ in range(6)]
        for p in procs:
            p.start()
        outcomes = [results.get(timeout=60) for _ in procs]
        for p in procs:
            p.join(timeout=60)
        failures += [o for o in outcomes if o != "ok"]
        with ResultStore(path) as store:
            assert store.integrity_ok() and len(store) == 0
    assert failures == []
