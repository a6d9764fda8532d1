"""MCAP recording I/O of the twin, ROS-free: rosbag2-compatible writing, streaming reading.

- :mod:`.cdr`: the CDR decoder/encoder of the twin's message types;
- :mod:`.schemas`: ``ros2msg`` schemas, type hashes and QoS metadata as rosbag2 writes them;
- :mod:`.writer`: :class:`BagWriter`, used by the recorder node (topics and types:
  :mod:`pneu_control.contract`);
- :mod:`.reader`: :func:`read_topics` (the twin's topics as columns), built on
  :mod:`.mcap_file` (the container, damaged files too), :mod:`.file_decoder` (records
  to topics) and :mod:`.topic_columns` (messages to columns);
- :mod:`.run_reader`: :func:`read_run` (a bag as a :class:`~pneu_twin.run.Run`: how
  states and setpoints are timed);
- :class:`BagError` (:mod:`.errors`) for bags that cannot be analysed.
"""
from .errors import BagError
from .reader import BagContents, read_topics
from .run_reader import read_run
from .schemas import OfferedQos
from .topic_columns import TopicData
from .writer import BagWriter

__all__ = ['BagContents', 'BagError', 'BagWriter', 'OfferedQos', 'TopicData', 'read_run',
           'read_topics']
