"""The recording files of a teaching session.

- :mod:`.mcap_writer`: one demonstration, one MCAP file (ROS 2 profile),
  written in batches by :mod:`.mcap_batch` with :mod:`.cdr` encoding and the
  message definitions of :mod:`.ros2_messages`;
- :mod:`.session_reader`: a session read back into ``klfd.Demonstration``;
- :mod:`.manifest`: ``manifest.json``; :mod:`.recovery`: files a crash left
  behind; :mod:`.session_directory`: one daemon per directory, recovery first;
- :mod:`.versions`: software versions stored with every recording.
"""
