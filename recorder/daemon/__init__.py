"""The teaching daemon and its local control API.

- :mod:`.daemon`: one world, one session directory, recording each
  demonstration; :mod:`.state_machine`: which command is allowed when;
- :mod:`.protocol`: the newline-delimited JSON requests and replies;
- :mod:`.server`: the loopback TCP or Unix socket; :mod:`.client`: its client;
- :mod:`.serve`: one daemon process's body; ``python -m recorder.daemon``
  (:mod:`.__main__`) runs it.
"""
