"""The recordings of a campaign's finished piles, for the quantities that need whole piles
(the summary keeps only ensemble moments); loaded once per Data and cached."""

from __future__ import annotations

from collections.abc import Callable

from ...pile import Pile
from ..extract import Data, Unavailable


def piles(data: Data, keep: Callable[[Pile], bool] | None = None) -> list[Pile]:
    """The complete piles of the campaign behind ``data`` (in the index's order; the
    recordings, not the index's statuses, say which are complete) for which ``keep`` is
    true; Unavailable without an index or without such a pile."""
    from ... import pile as pile_io
    from ...ensemble.index import Index

    if "piles" not in data.cache:
        try:
            index = Index.load(data.root)
        except Exception as exc:  # noqa: BLE001 - any unreadable index: no piles
            raise Unavailable(f"{data.root}: no campaign index ({exc})") from exc
        index.refresh()  # in memory only: the recordings say which piles are complete
        loaded = [
            pile_io.load(index.recording_path(name))
            for name, t in index.tasks.items()
            if t.status == "done"
        ]
        data.cache["piles"] = loaded
    out = [p for p in data.cache["piles"] if keep is None or keep(p)]
    if not out:
        raise Unavailable(f"{data.root}: no finished pile of the kind this quantity needs")
    return out


def point_piles(data: Data, point) -> list[Pile]:
    """The finished piles of one summary point (:class:`~taichipile.figures.extract.Point`):
    those whose parameters other than the seed are the point's."""
    want = _without_seed(point.summary.params)
    return piles(data, lambda p: _without_seed(p.params) == want)


def _without_seed(params) -> dict:
    flat = dict(params.flat())
    flat.pop("seed", None)
    flat.pop("checkpoint_every", None)  # does not change the pile
    return flat
