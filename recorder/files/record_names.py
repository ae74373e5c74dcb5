"""Names of the metadata and attachment records of a demonstration file,
in a module of their own so readers need not import the writer (and the
``mcap`` library) to know them."""

FACTS_METADATA = "klfd.demo"
"""Metadata record with the session facts (skill, demo index and type, goal, ...)."""
END_METADATA = "klfd.demo_end"
"""Metadata record written at a clean close (status, counts)."""
URDF_ATTACHMENT = "robot.urdf"
"""Attachment with the arm + tool URDF."""
RECOVERY_METADATA = "klfd.recovery"
"""Metadata record of a file rewritten by ``recorder.files.recovery``."""
CLOCK_OFFSET_FACT = "clock_offset_ns"
"""Key, in the facts record, of the wall-clock nanoseconds since 1970 at simulated time 0 (``mcap_writer``)."""
