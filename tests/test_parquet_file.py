"""The time-series Parquet encoder against Arrow's own writer, and read by DuckDB and Polars."""

from __future__ import annotations

import io
import math
import struct

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from auv_env.runs import logged
from auv_env.runs.parquet_file import ParquetFile

NAMES = ["t", "z", "theta", "delta_s", "hydro.drag.Z"]


def _columns(rows: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    cols = {"t": np.arange(rows) * 0.01}
    cols.update({n: rng.normal(size=rows) for n in NAMES[1:]})
    if rows > 3:  # the values a float column must keep bit for bit
        cols["z"][:4] = [np.nan, np.inf, -np.inf, -0.0]
        cols["delta_s"][:] = 0.0
    return cols


def _read(data: bytes) -> pa.Table:
    """A file's table, read through Arrow's own buffer reader.

    Not through a Python file object: pyarrow's thread pool can then abort the process at exit
    (apache/arrow#50482).
    """
    return pq.read_table(pa.BufferReader(data))


def _arrow_file(cols: dict[str, np.ndarray], run_id: str, logging: dict | None) -> bytes:
    """The same run written by Arrow's general writer (the independent implementation)."""
    buf = io.BytesIO()
    pq.write_table(logged.table(cols, run_id, logging), buf, row_group_size=logged.ROW_GROUP)
    return buf.getvalue()


@pytest.mark.parametrize("rows", [0, 1, 100, 25_000])
@pytest.mark.parametrize("dtype", ["float64", "float32"])
@pytest.mark.parametrize("run_id", ["paper_case1-0fe2b1308da8", "sweep-ü-ε"])
def test_a_file_reads_back_as_arrows_own_writer_writes_it(rows, dtype, run_id):
    cols = _columns(rows)
    logging = {"dtype": dtype}
    ours = _read(logged.encode(cols, run_id, logging))
    theirs = _read(_arrow_file(cols, run_id, logging))
    assert ours.schema.equals(theirs.schema, check_metadata=True)
    assert ours.schema.field("run_id").type == pa.dictionary(pa.int32(), pa.string())
    assert ours.column_names == theirs.column_names == ["run_id", *NAMES]
    for name in NAMES:  # bit for bit: NaN, the infinities and -0.0 included (Table.equals has NaN != NaN)
        a = ours[name].to_numpy()
        assert a.dtype == np.dtype(dtype)
        assert a.tobytes() == theirs[name].to_numpy().tobytes() == cols[name].astype(dtype).tobytes()
    assert ours["run_id"].equals(theirs["run_id"])
    assert ours["run_id"].to_pylist() == [run_id] * rows


def test_the_footer_describes_the_row_groups_the_file_holds():
    rows = 2 * logged.ROW_GROUP + 7
    cols = _columns(rows)
    data = logged.encode(cols, "r-1")
    meta = pq.ParquetFile(io.BytesIO(data)).metadata
    assert (meta.num_rows, meta.num_row_groups, meta.num_columns) == (rows, 3, len(NAMES) + 1)
    chunks = 0
    for g in range(meta.num_row_groups):
        group = meta.row_group(g)
        lo, hi = g * logged.ROW_GROUP, min(rows, (g + 1) * logged.ROW_GROUP)
        assert group.num_rows == hi - lo
        t = group.column(1).statistics  # ``t`` keeps statistics: readers skip row groups by time
        assert (t.min, t.max, t.null_count) == (cols["t"][lo], cols["t"][hi - 1], 0)
        rid = group.column(0).statistics
        assert (rid.min, rid.max) == ("r-1", "r-1")
        assert not any(group.column(c).is_stats_set for c in range(2, group.num_columns))
        for c in range(group.num_columns):
            col = group.column(c)
            assert col.compression == "SNAPPY"
            assert col.num_values == hi - lo
            chunks += col.total_compressed_size
        assert group.column(0).encodings == ("PLAIN", "RLE", "RLE_DICTIONARY")
        assert group.column(0).has_dictionary_page
    # every byte accounted for: magic, the chunks, the footer, its length, magic
    (footer,) = struct.unpack("<I", data[-8:-4])
    assert footer == meta.serialized_size
    assert len(data) == 4 + chunks + footer + 8
    assert data[:4] == data[-4:] == b"PAR1"


def test_a_row_groups_statistics_follow_the_formats_rules_for_floats():
    out = io.BytesIO()
    f = ParquetFile(out, ["t", "x"], np.float64, "r", {}, stats=("t", "x"))
    f.write_group(np.array([[0.0, 1.0, 2.0], [np.nan, np.nan, np.nan]]))  # a zero minimum, an all-NaN column
    f.write_group(np.array([[-3.0, np.nan, -0.0], [1.0, 2.0, 3.0]]))  # NaN is left out of min / max
    f.close()
    meta = pq.ParquetFile(io.BytesIO(out.getvalue())).metadata
    t0, x0 = meta.row_group(0).column(1).statistics, meta.row_group(0).column(2)
    assert math.copysign(1.0, t0.min) == -1.0 and t0.min == 0.0 and t0.max == 2.0  # a zero minimum is -0.0
    assert not x0.is_stats_set  # all NaN: no min / max
    t1 = meta.row_group(1).column(1).statistics
    assert (t1.min, t1.max) == (-3.0, 0.0) and math.copysign(1.0, t1.max) == 1.0  # a zero maximum is +0.0
    x1 = meta.row_group(1).column(2).statistics
    assert (x1.min, x1.max) == (1.0, 3.0)


class _Calls(io.BytesIO):
    """A file that counts the calls that write to it."""

    def __init__(self):
        super().__init__()
        self.calls = 0

    def write(self, b):
        self.calls += 1
        return super().write(b)

    def writelines(self, lines):
        self.calls += 1
        for b in lines:
            super().write(b)


@pytest.mark.parametrize("groups", [0, 1, 3])
def test_short_row_groups_are_held_and_a_one_group_file_is_written_at_once(groups):
    # a short group waits for the next write (the next group or the footer): the same bytes, fewer calls
    blocks = [np.arange(6.0).reshape(2, 3) + g for g in range(groups)]
    held = _Calls()
    f = ParquetFile(held, ["t", "x"], np.float64, "r", {})
    for b in blocks:
        f.write_group(b)
        assert held.calls == 0
    f.close()
    assert held.calls == 1
    table = pq.read_table(io.BytesIO(held.getvalue()))
    assert (
        table.num_rows == 3 * groups and pq.ParquetFile(io.BytesIO(held.getvalue())).num_row_groups == groups
    )
    if groups:
        assert table.column("x").to_pylist() == [v for b in blocks for v in b[1]]


def test_a_long_row_group_is_written_when_it_is_made():
    out = _Calls()
    f = ParquetFile(out, ["t"], np.float64, "r", {})
    f.write_group(np.random.default_rng(0).random((1, 200_000)))  # 1.6 MB of pages
    assert out.calls == 1
    f.close()
    assert out.calls == 2 and pq.read_table(io.BytesIO(out.getvalue())).num_rows == 200_000


def test_a_block_of_the_wrong_shape_is_refused_with_its_shape():
    f = ParquetFile(io.BytesIO(), ["t", "x"], np.float64, "r", {})
    with pytest.raises(ValueError, match=r"a row group is \(2, rows >= 1\), not \(3, 4\)"):
        f.write_group(np.zeros((3, 4)))
    with pytest.raises(ValueError, match=r"not \(2, 0\)"):
        f.write_group(np.zeros((2, 0)))


def test_duckdb_and_polars_read_a_folder_of_files_as_one_table(tmp_path):
    duckdb = pytest.importorskip("duckdb")
    pl = pytest.importorskip("polars")
    runs = {"run-a": _columns(250, seed=1), "run-b": _columns(40, seed=2)}
    for i, (rid, cols) in enumerate(runs.items()):
        logged.write(cols, rid, {"dtype": "float32"} if i else None, str(tmp_path / f"{rid}.parquet"))
    files = f"read_parquet('{tmp_path}/*.parquet', union_by_name = true)"
    rows = duckdb.sql(
        f"SELECT run_id, count(*), sum(theta), max(t) FROM {files} GROUP BY run_id ORDER BY run_id"
    ).fetchall()
    for (rid, n, theta, t_max), (name, cols) in zip(rows, runs.items(), strict=True):
        dtype = np.float32 if name == "run-b" else np.float64
        assert (rid, n) == (name, len(cols["t"]))
        assert theta == pytest.approx(float(cols["theta"].astype(dtype).astype(float).sum()), rel=1e-12)
        assert t_max == pytest.approx(float(cols["t"].astype(dtype)[-1]), rel=1e-7)
    frame = pl.read_parquet(tmp_path / "run-a.parquet")
    assert frame.columns == ["run_id", *NAMES]
    for name in NAMES:
        assert frame[name].to_numpy().tobytes() == runs["run-a"][name].tobytes()
    assert frame["run_id"].unique().to_list() == ["run-a"]


def test_a_row_group_written_page_by_page_is_the_same_file_to_a_path_and_to_memory(tmp_path):
    """A row group over 1 MiB goes out page by page (the encoder's buffers as they are), not joined."""
    names = ["t", *(f"c{i}" for i in range(130))]
    rows = logged.ROW_GROUP
    rng = np.random.default_rng(3)
    cols = {n: rng.normal(size=rows) for n in names}
    cols["t"] = np.arange(rows) * 0.01
    assert 8 * rows * len(names) > 1 << 20
    path = tmp_path / "long.parquet"
    logged.write(cols, "r-long", None, str(path))
    data = logged.encode(cols, "r-long")
    assert path.read_bytes() == data
    table = _read(data)
    assert table.num_rows == rows and table.column_names == ["run_id", *names]
    for n in names:
        assert table[n].to_numpy().tobytes() == cols[n].tobytes()


@pytest.mark.parametrize("pieces", [1, 3])
def test_a_spooled_files_record_is_the_one_its_bytes_give(tmp_path, pieces):
    """The manifest's size and SHA-256 of a spooled file come from the bytes as written, not read back."""
    from auv_env.runs.outputs import file_record

    names = ["t", *(f"c{i}" for i in range(117))]
    rows = 4_000  # three pieces of 4,000: a row group of 10,000 rows of 118 columns goes out page by page
    spool = logged.SeriesSpool(str(tmp_path / "raw"), names, "r-1")
    rng = np.random.default_rng(4)
    for p in range(pieces):
        cols = {n: rng.normal(size=rows) for n in names}
        cols["t"] = (p * rows + np.arange(rows)) * 0.01
        spool.write(cols)
    written = spool.finish(str(tmp_path / "timeseries.parquet"))
    assert written.record == file_record(tmp_path / "timeseries.parquet")
    assert written.record["size"] == (tmp_path / "timeseries.parquet").stat().st_size
    assert pq.read_metadata(written.path).num_rows == pieces * rows


@pytest.mark.parametrize("run_id", ["r", "monte_carlo_disturbance-0017d9561861", "sweep-ü-ε", "\x7f\x7f"])
@pytest.mark.parametrize("every", [1, 10])
def test_the_stored_arrow_schema_is_the_one_arrow_serializes(run_id, every):
    """ARROW:schema is made from a cached serialization with the run id written over a stand-in."""
    names = ("t", "z", "run_id_like")
    schema = logged._schema(names, "<f8").with_metadata({"run_id": run_id, "every": str(every)})
    assert logged._arrow_schema(names, "<f8", run_id, every) == schema.serialize().to_pybytes()


@pytest.mark.parametrize("length", range(1, 40))
def test_the_footers_arrow_schema_text_is_the_base64_of_the_schema(length):
    """The footer's ARROW:schema text is the base64 of the whole schema.

    Made from the cached base64 with the run id's groups of three bytes encoded anew: the same text
    wherever the id falls in a group and however long it is.
    """
    import base64

    names = ("t", "z")
    for k in range(3):
        run_id = "".join("abc-9"[(i + k) % 5] for i in range(length)) if k < 2 else "ü" * (length // 2 + 1)
        whole = base64.b64encode(logged._arrow_schema(names, "<f8", run_id, 1 + k))
        assert logged._arrow_schema_text(names, "<f8", run_id, 1 + k) == whole


def test_a_block_of_another_float_type_is_stored_and_summarized_in_the_files():
    """The statistics come from the values as stored: a float64 block in a float32 file gives float32 ones."""
    out = io.BytesIO()
    f = ParquetFile(out, ["t"], np.float32, "r", {}, stats=("t",))
    f.write_group(np.array([[0.1, 2.5, -1.0 / 3.0]]))
    f.close()
    group = pq.ParquetFile(pa.BufferReader(out.getvalue())).metadata.row_group(0)
    t = group.column(1).statistics
    assert t.physical_type == "FLOAT"
    assert (t.min, t.max) == (float(np.float32(-1.0 / 3.0)), 2.5)
    assert _read(out.getvalue())["t"].to_numpy().tobytes() == np.float32([0.1, 2.5, -1.0 / 3.0]).tobytes()


def _snappy_inputs() -> list[bytes]:
    rng = np.random.default_rng(5)
    out = [b"", b"a", b"abcd" * 3, bytes(70_000), bytes(200_000), rng.bytes(100_000), b"xyz" * 50_000]
    out.append(np.repeat(np.frombuffer(rng.bytes(5_000), np.uint8), 7).tobytes())  # runs of 7
    out.append((np.arange(30_000) * 0.01).tobytes())  # a time column: short matches in every value
    out += [rng.integers(0, 3, n, dtype=np.uint8).tobytes() for n in [*range(0, 80), 65_535, 65_536, 65_537]]
    return out


def test_the_libraries_snappy_is_read_back_by_arrows_decoder():
    """Every length and kind of data: literals of each length form, copies near and far, 64 KiB fragments."""
    from auv_env.runs import parquet_file

    native = parquet_file._native()
    assert native is not None, "the plugin library lacks auv_parquet_columns: rebuild the package"
    codec = pa.Codec("snappy")
    for data in _snappy_inputs():
        packed = native.snappy(data)
        assert len(packed) <= native.bound(len(data)) - 16  # the 16 bytes a short literal may touch
        assert codec.decompress(packed, decompressed_size=len(data), asbytes=True) == data, len(data)
    assert len(native.snappy(bytes(65_536))) < 3_100  # a page of zeros: 64-byte copies, 3 bytes each


@pytest.mark.parametrize("rows", [1, 101, 25_000])
@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_the_c_and_the_python_encoder_write_the_same_table_in_the_same_layout(monkeypatch, rows, dtype):
    """The library's pages and Arrow's Snappy in Python: the same values, schema, chunks and statistics."""
    from auv_env.runs import parquet_file

    cols = _columns(rows, seed=6)
    c_file = logged.encode(cols, "r-1", {"dtype": dtype})
    monkeypatch.setenv("AUV_NATIVE_PARQUET", "0")
    parquet_file._native.cache_clear()
    try:
        assert parquet_file._native() is None
        py_file = logged.encode(cols, "r-1", {"dtype": dtype})
    finally:
        monkeypatch.delenv("AUV_NATIVE_PARQUET")
        parquet_file._native.cache_clear()
    ours, theirs = _read(c_file), _read(py_file)
    assert ours.schema.equals(theirs.schema, check_metadata=True)
    for name in ours.column_names[1:]:
        assert ours[name].to_numpy().tobytes() == theirs[name].to_numpy().tobytes()
    a, b = pq.ParquetFile(pa.BufferReader(c_file)).metadata, pq.ParquetFile(pa.BufferReader(py_file)).metadata
    assert (a.num_rows, a.num_row_groups, a.num_columns) == (b.num_rows, b.num_row_groups, b.num_columns)
    for g in range(a.num_row_groups):
        for c in range(a.num_columns):
            x, y = a.row_group(g).column(c), b.row_group(g).column(c)
            assert (x.compression, x.encodings, x.num_values) == (y.compression, y.encodings, y.num_values)
            assert x.total_uncompressed_size == y.total_uncompressed_size
            assert x.is_stats_set == y.is_stats_set and (not x.is_stats_set or x.statistics == y.statistics)
        # the compressed sizes differ by the encoders' choice of matches, within a few percent
        size = sum(a.row_group(g).column(c).total_compressed_size for c in range(a.num_columns))
        assert size == pytest.approx(
            sum(b.row_group(g).column(c).total_compressed_size for c in range(b.num_columns)), rel=0.05
        )


def test_threads_writing_files_at_once_write_each_one_whole():
    """The encoder's buffers are per thread: eight threads, each its own files, every file as alone."""
    import concurrent.futures

    runs = {f"r-{i}": _columns(300 + 37 * i, seed=10 + i) for i in range(8)}
    alone = {rid: logged.encode(cols, rid) for rid, cols in runs.items()}
    with concurrent.futures.ThreadPoolExecutor(8) as pool:
        for _ in range(5):
            together = dict(zip(runs, pool.map(lambda kv: logged.encode(kv[1], kv[0]), runs.items())))
            assert together == alone


def test_packed_tails_are_the_tails_packed_with_the_changed_ones_in_place():
    """A row group's chunk tails: the plain ones packed once, the statistics' columns spliced in."""
    from auv_env.runs import parquet_file as pf

    plain = pf._PLAIN_TAIL
    for ncol, changed in (
        (1, {}),
        (1, {0: b"abc"}),
        (5, {0: b"x" * 40, 3: b"", 4: b"yz"}),
        (119, {7: b"q" * 3}),
    ):
        tails = [changed.get(c, plain) for c in range(ncol)]
        joined, at, address = pf._packed_tails(ncol, tuple(sorted(changed.items())))
        want_joined, want_at = pf._pack(tails)
        assert joined == want_joined and at.tolist() == want_at.tolist() and address == at.ctypes.data
    assert pf._packed_tails(4, ())[1].tolist() == [
        0,
        len(plain),
        2 * len(plain),
        3 * len(plain),
        4 * len(plain),
    ]
