"""Read the twin's topics of a bag back as columns, ROS-free: ``mcap`` for the
container (:mod:`.mcap_file`), :mod:`.cdr` for the messages.

A bag is one ``.mcap`` file or a rosbag2 bag folder (``metadata.yaml`` plus its
``.mcap`` files).  Streaming: messages are decoded in batches per topic and only the
decoded columns are kept, so memory holds one chunk plus the columns, never the raw
messages of the whole bag; :func:`stream_topics` keeps nothing and hands each batch
on.  What could not be read is reported, not hidden (:class:`BagContents`: cut files,
skipped chunks, notes); the recorder's own count of lost messages (the
``pneu_twin.recording`` metadata record, :mod:`.recording_info`) is read too, and a
bag without it has unknown losses.  Building a :class:`~pneu_twin.run.Run` (how
states and setpoints are timed) is :mod:`.run_reader`'s.
"""
from __future__ import annotations

import os
from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path

from .errors import BagError
from .file_decoder import SkippedChunk
from .mcap_file import read_file
from .recording_info import TopicLoss, merge_recordings
from .topic_columns import BatchSink, TopicData


@dataclass(frozen=True)
class BagContents:
    """What :func:`read_topics` found.

    :param topics: decoded twin topics that have at least one message.
    :param truncated: a file ended before its footer; ``topics`` holds what was readable.
    :param other_topics: topics in the bag that were not decoded (not asked for or
        not twin topics).
    :param files: the ``.mcap`` files read.
    :param skipped: chunks that could not be read.
    :param notes: what the user should know about how the file was read (one line
        each): a missing summary, skipped chunks, where a cut file ends.
    :param losses: the recorder's per-topic delivery counts; None when the bag has no
        ``pneu_twin.recording`` record (losses unknown).
    """

    topics: dict[str, TopicData]
    truncated: bool
    other_topics: tuple[str, ...] = ()
    files: tuple[Path, ...] = field(default_factory=tuple)
    skipped: tuple[SkippedChunk, ...] = ()
    notes: tuple[str, ...] = ()
    losses: dict[str, TopicLoss] | None = None


def bag_files(path: str | os.PathLike[str]) -> list[Path]:
    """The ``.mcap`` files of a bag: the file itself, or those of a rosbag2 bag folder.

    :raises BagError: when nothing readable is there.
    """
    bag = Path(path)
    if not bag.exists():
        raise BagError(f'{bag}: no such file or folder')
    if bag.is_file():
        return [bag]
    listed: list[Path] = []
    metadata = bag / 'metadata.yaml'
    if metadata.is_file():
        import yaml   # only for bag folders
        try:
            info = yaml.safe_load(metadata.read_text()) or {}
            names = info.get('rosbag2_bagfile_information', {}).get('relative_file_paths', [])
            listed = [bag / name for name in names if (bag / name).is_file()]
        except (yaml.YAMLError, AttributeError):
            listed = []
    files = listed or sorted(bag.glob('*.mcap'))
    if not files:
        raise BagError(f'{bag}: a folder without .mcap files')
    return files


def read_topics(path: str | os.PathLike[str],
                topics: Collection[str] | None = None) -> BagContents:
    """Decode the twin's topics of a bag (file or rosbag2 folder).

    :param path: an ``.mcap`` file or a rosbag2 bag folder.
    :param topics: twin topics to decode (default: all twin topics).
    :raises BagError: when the file is missing or not MCAP, a channel of a twin topic
        has another type, encoding or definition, or a message does not decode.
    """
    contents = _read_bag(path, topics, None, indexed_only=False)
    assert contents is not None
    return contents


def stream_topics(path: str | os.PathLike[str], topics: Collection[str] | None,
                  sink: BatchSink) -> BagContents | None:
    """Decode the twin's topics of a bag batch by batch, keeping nothing: each batch
    (a chunk's messages of one topic, in file order) goes to ``sink(topic, data)``.

    Only files with a sound chunk index are streamed (their chunks are read in file
    order, a chunk without a wanted topic is not decompressed).

    :returns: what :func:`read_topics` returns, with ``topics`` empty; None when a file
        has no sound index (cut short, unindexed): what ``sink`` received then is not
        the whole bag and the caller must read it with :func:`read_topics`.
    :raises BagError: as :func:`read_topics`.
    """
    return _read_bag(path, topics, sink, indexed_only=True)


def _read_bag(path: str | os.PathLike[str], topics: Collection[str] | None,
              sink: BatchSink | None, indexed_only: bool) -> BagContents | None:
    files = bag_files(path)
    parts: dict[str, list[TopicData]] = {}
    others: set[str] = set()
    truncated = False
    skipped: list[SkippedChunk] = []
    notes: list[str] = []
    recordings: list[dict[str, TopicLoss] | None] = []
    for file in files:
        decoder, cut = read_file(file, topics, sink, indexed_only=indexed_only)
        if decoder is None:
            return None
        truncated |= cut
        others |= decoder.others
        skipped += decoder.skipped
        notes += decoder.notes + [chunk.describe() for chunk in decoder.skipped]
        recordings.append(decoder.recording)
        for topic, accumulator in decoder.accumulators.items():
            data = accumulator.result()
            if len(data):
                parts.setdefault(topic, []).append(data)
    decoded = {topic: TopicData.joined(datas) for topic, datas in parts.items()}
    # Losses are known only when every file says them.
    losses = (merge_recordings(recordings)   # type: ignore[arg-type]
              if recordings and all(r is not None for r in recordings) else None)
    return BagContents(decoded, truncated, tuple(sorted(others - set(decoded))),
                       tuple(files), tuple(skipped), tuple(notes), losses)

