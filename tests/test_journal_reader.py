"""The journal's schema is read only through record/journal.py: `status`, the flux recomputation
and the campaign's checks open it with ``JournalReader``, which never writes (not even the columns
a newer release adds), and `status` walks the resume chain with the journal's own ``run_chain``."""
import sqlite3
from types import SimpleNamespace

import pytest

from missionbot.console.status import status_of
from missionbot.record.journal import FluxFields, Journal, JournalReader, Progress


def _journal(path):
    """Run 1 of m measures a; run 2 resumes it and measures b; run 3 of another mission measures c."""
    j = Journal(path, durable=False)
    first = j.start_run("m", "m.yaml", "field", 1, None)
    a = j.open_measurement(first, "m", "a", 1.0, 30.0, (1.0, 2.0, 90.0), (0.01, 0.5), closure_t=1.0, gas="N2O")
    j.add_samples(a, [SimpleNamespace(t=1.5, time=100.5, diag=0, value=330.0, ok=True, h2o=0.01)])
    j.close_measurement(a, 31.0, 30.0, "completed")
    j.set_flux(a, FluxFields(12.5, 1.0, "linear", 40, 0.99))
    j.end_run(first, "aborted")
    second = j.start_run("m", "m.yaml", "field", 1, first)
    j.open_measurement(second, "m", "b", 5.0, 30.0, (3.0, 4.0, 180.0), (0.02, 0.4))
    j.save_progress(Progress("m", second, 1, "b", "Measure", 1, 0, "down", 3.0))
    j.log_action(second, 6.0, "web 127.0.0.1", "pause")
    other = j.start_run("n", "n.yaml", "field", 2, None)
    j.open_measurement(other, "n", "c", 1.0, 30.0, (0.0, 0.0, 0.0), (0.0, 0.0))
    j.close()
    return first, second, other


def test_status_shows_the_plots_of_the_resume_chain_and_nothing_else(tmp_path):
    db = tmp_path / "j.db"
    first, second, other = _journal(db)
    facts = status_of(str(db), second)
    assert [(p["waypoint_id"], p["run_id"]) for p in facts["plots"]] == [("a", first), ("b", second)]
    assert facts["plots"][0]["flux"] == 12.5 and facts["plots"][1]["status"] == "started"
    assert facts["progress"]["phase"] == "Measure" and facts["progress"]["updated_utc"]
    assert [a["action"] for a in facts["operator_actions"]] == ["pause"]
    assert facts["state"].startswith("unfinished")
    latest = status_of(str(db))
    assert latest["run"]["id"] == other and [p["waypoint_id"] for p in latest["plots"]] == ["c"]
    with pytest.raises(LookupError, match="no run 9"):
        status_of(str(db), 9)


def test_the_reader_never_writes_and_needs_the_journal_to_exist(tmp_path):
    db = tmp_path / "j.db"
    _journal(db)
    with JournalReader(db) as journal:
        with pytest.raises(sqlite3.OperationalError, match="readonly"):
            journal.db.execute("DELETE FROM measurements")
        assert len(journal.measurements()) == 3
    with pytest.raises(sqlite3.OperationalError):
        JournalReader(tmp_path / "none.db")
    assert not (tmp_path / "none.db").exists()


def test_an_older_journal_is_read_as_it_is(tmp_path):
    """A journal from before the h2o column and the operator actions: read, not upgraded."""
    db = tmp_path / "old.db"
    con = sqlite3.connect(db)
    con.executescript("CREATE TABLE runs (id INTEGER PRIMARY KEY, mission TEXT, resumed_from INTEGER);"
                      "INSERT INTO runs VALUES (1, 'm', NULL), (2, 'm', 1), (3, 'm', 2);"
                      "CREATE TABLE samples (measurement_id INTEGER, t REAL, instrument_time REAL, diag INTEGER,"
                      " value REAL, ok INTEGER);"
                      "INSERT INTO samples VALUES (7, 2.0, 102.0, 0, 331.0, 1), (7, 1.0, 101.0, 4, NULL, 0);")
    con.close()
    with JournalReader(db) as journal:
        assert journal.run_chain(3) == [3, 2, 1] and journal.latest_run_id() == 3
        kept = journal.kept_samples(7)
        assert [(s.t, s.diag, s.value, s.ok, s.h2o) for s in kept] == [(2.0, 0, 331.0, True, None),
                                                                       (1.0, 4, None, False, None)]
        assert journal.operator_actions(1) == []
    assert "h2o" not in {row[1] for row in sqlite3.connect(db).execute("PRAGMA table_info(samples)")}


def test_records_with_a_series_are_the_run_s_gas_measurements(tmp_path):
    db = tmp_path / "j.db"
    first, second, _ = _journal(db)
    with JournalReader(db) as journal:
        assert [r["waypoint_id"] for r in journal.measurements_with_series(first)] == ["a"]
        assert journal.measurements_with_series(second) == []  # measured without an analyzer
        assert [s.h2o for s in journal.kept_samples(journal.measurements_with_series(first)[0]["id"])] == [0.01]
        assert [r["waypoint_id"] for r in journal.measurements_of_runs("m", [first, second, 3])] == ["a", "b"]


def test_status_reads_a_journal_being_written_as_far_as_it_is_committed(tmp_path):
    db = tmp_path / "j.db"
    writer = Journal(db, durable=False)
    run = writer.start_run("m", "m.yaml", "field", 1, None)
    writer.save_progress(Progress("m", run, 0, "a", "Navigate", 0, 0, "up"))
    assert status_of(str(db))["progress"]["phase"] == "Navigate"
    with writer.transaction():
        writer.open_measurement(run, "m", "a", 1.0, 30.0, (0.0, 0.0, 0.0), (0.0, 0.0))
        assert status_of(str(db))["plots"] == []  # not committed yet
    assert [p["waypoint_id"] for p in status_of(str(db))["plots"]] == ["a"]
    writer.close()
