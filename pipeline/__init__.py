"""``klfd run``: the whole chain (teach → learn → evaluate, plus the letters
experiment) on the default sessions, resumable stage by stage, ending in a
results report."""
