"""A recording is H5MD 1.1 as far as the rules it uses go, checked by walking the file
with plain h5py (and, where it is installed, read back with the independent pyh5md):
the h5md group, the box, fixed-length strings, time-dependent elements, the id element
of a varying grain count, species, and connectivity referring to the grains."""

from pathlib import Path

import h5py
import numpy as np
import pytest

import taichipile as tp
from taichipile.pile import LOG_FIELDS
from taichipile.recording import write_recording

REFERENCE = Path(__file__).resolve().parents[1] / "recordings" / "reference_n300_mu1.h5"


def fixed_length(attrs: h5py.AttributeManager, name: str) -> list[str]:
    """The attribute's strings, asserting H5MD's fixed-length string type."""
    dtype = attrs.get_id(name).dtype
    info = h5py.check_string_dtype(dtype)
    assert info is not None and info.length is not None, f"{name} is not fixed-length: {dtype}"
    return [v.decode(info.encoding) for v in np.atleast_1d(attrs[name])]


def time_dependent_elements(h5: h5py.File) -> dict[str, h5py.Group]:
    found = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Group) and "value" in obj:
            found[name] = obj

    h5.visititems(visit)
    return found


def check_h5md(path: Path) -> None:
    with h5py.File(path, "r") as h5:
        md = h5["h5md"]
        assert md.attrs["version"].dtype.kind == "i" and list(md.attrs["version"]) == [1, 1]
        (author,) = fixed_length(md["author"].attrs, "name")
        assert author and author != "taichipile"
        assert fixed_length(md["creator"].attrs, "name") == ["taichipile"]
        assert fixed_length(md["creator"].attrs, "version")[0] == tp.__version__
        for name, group in h5["particles"].items():
            box = group["box"]
            assert box.attrs["dimension"] == 2 and box.attrs["dimension"].dtype.kind == "i"
            assert fixed_length(box.attrs, "boundary") == ["none", "none"], name
        elements = time_dependent_elements(h5)
        assert {"particles/grains/position", "particles/grains/id"} <= set(elements)
        assert {f"observables/growth/{f}" for f in LOG_FIELDS} <= set(elements)
        for name, element in elements.items():
            step, value = element["step"], element["value"]
            assert step.dtype.kind == "i" and step.ndim == 1, name
            assert value.shape[0] == step.shape[0], name
            assert (np.diff(step[()]) > 0).all(), f"{name}: steps not increasing"
        grains = h5["particles/grains"]
        n = len(grains["radius"])
        ids = grains["id/value"]
        assert ids.fillvalue == -1 and ids.shape == grains["position/value"].shape[:2]
        assert grains["id/step"] == grains["position/step"]  # one dataset, hard-linked
        for k, count in enumerate(grains["position/step"][()]):
            row = ids[k]
            np.testing.assert_array_equal(row[row != -1], np.arange(count))
        species = grains["species"][()]
        assert species.dtype.kind == "i" and species.shape == (n,) and set(species) <= {0, 1}
        for name, tuples in h5["connectivity"].items():
            assert tuples.dtype.kind == "i" and tuples.ndim in (1, 2), name
            assert h5[tuples.attrs["particles_group"]] == grains, name
            assert tuples.size == 0 or 0 <= tuples[()].min() <= tuples[()].max() < n, name


def test_reference_recording_follows_h5md():
    check_h5md(REFERENCE)


def test_saved_pile_follows_h5md_with_species_and_contacts_in_place(tmp_path):
    ref = tp.load(REFERENCE)
    path = ref.save(tmp_path / "saved.h5", author="Ada Lovelace")
    check_h5md(path)
    with h5py.File(path, "r") as h5:
        assert fixed_length(h5["h5md/author"].attrs, "name") == ["Ada Lovelace"]
        m = ref.params.model
        small = h5["particles/grains/species"][()] == 0
        np.testing.assert_array_equal(ref.radius[small], m.radius_small)
        np.testing.assert_array_equal(ref.radius[~small], m.radius_large)
        assert 0 < small.sum() < ref.n
        pairs = h5["connectivity/contacts"][()]
        np.testing.assert_array_equal(pairs, np.stack([ref.contacts.i, ref.contacts.j], 1))
        np.testing.assert_array_equal(h5["observables/contacts/force"], ref.contacts.force)
        np.testing.assert_array_equal(h5["connectivity/floor_contacts"], ref.floor.i)
        np.testing.assert_array_equal(h5["observables/floor_contacts/force"], ref.floor.force)
        for field in LOG_FIELDS:
            np.testing.assert_array_equal(
                h5[f"observables/growth/{field}/step"], np.arange(1, ref.n + 1)
            )


def test_author_comes_from_the_argument_the_environment_or_is_unknown(tmp_path, monkeypatch):
    pile = tp.load(REFERENCE)

    def author(path):
        with h5py.File(path, "r") as h5:
            return fixed_length(h5["h5md/author"].attrs, "name")[0]

    monkeypatch.delenv("TAICHIPILE_AUTHOR", raising=False)
    assert author(write_recording(tmp_path / "a.h5", pile)) == "unknown"
    monkeypatch.setenv("TAICHIPILE_AUTHOR", "Émilie du Châtelet")
    assert author(write_recording(tmp_path / "b.h5", pile)) == "Émilie du Châtelet"
    assert author(write_recording(tmp_path / "c.h5", pile, author="Ada")) == "Ada"


def test_independent_reader_pyh5md_reads_the_elements():
    pyh5md = pytest.importorskip("pyh5md")
    pile = tp.load(REFERENCE)
    with pyh5md.File(str(REFERENCE), "r") as f:
        grains = f["particles/grains"]
        position = pyh5md.element(grains, "position")
        ids = pyh5md.element(grains, "id")
        assert isinstance(position, pyh5md.TimeElement) and isinstance(ids, pyh5md.TimeElement)
        np.testing.assert_array_equal(position.step[()], pile.snapshots.n)
        for k, count in enumerate(position.step[()]):
            present = ids.value[k] != -1
            np.testing.assert_array_equal(position.value[k][present], pile.snapshots.positions(k))
            assert present.sum() == count
        energy = pyh5md.element(f["observables/growth"], "energy")
        np.testing.assert_array_equal(energy.value[()], pile.log["energy"])
        species = pyh5md.element(grains, "species")
        assert isinstance(species, pyh5md.FixedElement) and species.shape == (pile.n,)


def test_grow_names_its_author_in_the_recording(tmp_path, monkeypatch):
    monkeypatch.setenv("TAICHIPILE_AUTHOR", "not this one")
    path = tmp_path / "grown.h5"
    tp.grow(n=6, snapshot_every=2, recording=path, author="Sophie Germain")
    check_h5md(path)
    with h5py.File(path, "r") as h5:
        assert fixed_length(h5["h5md/author"].attrs, "name") == ["Sophie Germain"]
        np.testing.assert_array_equal(h5["particles/grains/position/step"], [2, 4, 6])
        np.testing.assert_array_equal(h5["particles/grains/id/value"][0], [0, 1, -1, -1, -1, -1])
