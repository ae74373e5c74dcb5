"""The teaching station: teach the simulated arm by hand from a browser
(``klfd station --session FILE --out DIR``).

::

    browser page (page.html) ──WebSocket, loopback, same Origin/Host only──► server.StationServer
        ├─ hand moves ──► hand_target.HandTarget ◄── hand_driver.HandDriver ──hand requests──► TeachingDaemon
        ├─ teaching commands (start, keyframe, segment, end, discard, reset) ──► TeachingDaemon.handle
        └─ replay ──► replay.replay_skill (evaluation's computed-torque controller on the daemon's arm)
    TeachingDaemon observers:
        ├─ viewer_blueprints.teaching_recording ──► DIR/teach.rrd and the live Rerun web viewer
        │      (iframe, served with its data through workstation.viewer_proxy, Host/Origin checked)
        └─ live_demonstrations.LiveDemonstrations ──each end──► live_learning.LiveLearner
                                                            ──► DIR/model/klfd.spd.json, reproduction in the view
                                                            └─ baseline_fitter (niced process)
                                                               ──► DIR/model/gmm_gmr.json

Modules: ``hand_target`` (the pose the page moves), ``hand_driver`` (streams
it to the daemon at real-time pace and measures the real-time factor),
``live_demonstrations`` (the demonstrations in memory), ``live_learning``
(relearning in the background), ``baseline_fitter`` (GMM+GMR in a separate,
lower-priority process), ``input_delay`` (how long the page's moves take to
arrive), ``replay`` (playing the skill on the arm), ``server`` (page and
WebSocket, with the Origin/Host checks of ``workstation.page_security``),
``station`` (wiring it together, with the Rerun web viewer process of
``viewer_blueprints.viewer_process``). CPU, the live view and the page's
input: ``docs/station-live-view.md``. A skill of two objects
(``scoop_pour``) is taught at the session's teaching placements, relearned
with its task-parameterised SPD and replayed at a placement
(``docs/task-parameters.md``, "Teaching it at the station").
"""
