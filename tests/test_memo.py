"""training.memo: computed once per key and code, read back, recomputed on a broken file."""

from training.memo import remembered


def test_remembered_computes_once_per_key(tmp_path, monkeypatch):
    monkeypatch.setenv("PLANEXEC_CACHE_DIR", str(tmp_path))
    calls = []

    def compute(value):
        def run():
            calls.append(value)
            return {"value": value, "nan": float("nan")}
        return run

    first = remembered("unit", ["a", 1], compute(1))
    again = remembered("unit", ["a", 1], compute(2))
    other = remembered("unit", ["a", 2], compute(3))
    assert calls == [1, 3] and first["value"] == again["value"] == 1 and other["value"] == 3
    assert again["nan"] != again["nan"]  # NaN survives the round trip
    for path in (tmp_path / "training" / "unit").glob("*.json"):
        path.write_text("{broken")
    assert remembered("unit", ["a", 1], compute(4))["value"] == 4 and calls[-1] == 4
