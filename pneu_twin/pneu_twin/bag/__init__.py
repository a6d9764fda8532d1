"""MCAP recording I/O of the twin, ROS-free: rosbag2-compatible writing, streaming reading.

- :mod:`.cdr`: the CDR decoder/encoder of the twin's message types;
- :mod:`.schemas`: ``ros2msg`` schemas, type hashes and QoS metadata as rosbag2 writes them;
- :mod:`.writer`: :class:`BagWriter`, used by the recorder node;
- :mod:`.reader`: :func:`read_run` (a bag as a :class:`~pneu_twin.run.Run`),
  :func:`read_topics`, and :class:`BagError` for bags that cannot be analysed.
"""
from .reader import BagContents, BagError, TopicData, read_run, read_topics
from .schemas import OfferedQos
from .writer import BagWriter

__all__ = ['BagContents', 'BagError', 'BagWriter', 'OfferedQos', 'TopicData', 'read_run',
           'read_topics']
