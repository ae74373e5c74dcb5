"""The virtual teacher (paper §5.2.1, §5.2.2).

- :mod:`.teacher`: the seeded scripted teacher for the three skills and
  three demonstration types; :mod:`.skill_plans`: what it shows per skill;
- :mod:`.goals`: the goal locations taught and held out;
- :mod:`.session_config`: scripted sessions (``sessions/*.toml``);
- :mod:`.script_runner`: a script played against a bare world (no daemon);
- :mod:`.teach_session`: a whole session played through the daemon's API.
"""
