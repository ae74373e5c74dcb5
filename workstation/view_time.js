// The time the Rerun web viewer shows, posted to the page that frames it (added to the viewer's page by
// workstation/viewer_proxy.py; KLFD_VIEW_TIME = {framers: [origins], timeline: name} is set before this).
//
// Twice a second: the viewer's state (`window._handle.viewer_state()`, the encoded GetStateResponse of
// Rerun's Viewer Control API, computed at once, no waiting for a frame) is decoded for the active
// recording's cursor on the timeline and the newest time it holds there, and posted as
// {klfd: "view_time", timeline, time_s, newest_s} (seconds; null when not known yet) to each framing origin
// (a message to another origin is dropped by the browser). Field numbers, as Rerun 0.41 encodes them:
// GetStateResponse 2 active recording id, 3 recordings; Recording 1 id, 2 timelines, 3 current position;
// Timeline 1 {1 name}, 3 range {1 start, 2 end} (ns); current position 1 {1 timeline name}, 3 {1 time} (ns).
"use strict";
(() => {
  const PERIOD_MS = 500;
  const text = new TextDecoder();

  function fields(bytes) {  // [[number, wire type, value]] of one message; varints as Numbers
    const out = [];
    let i = 0;
    const varint = () => {
      let value = 0, scale = 1;
      for (;;) {
        if (i >= bytes.length) throw new Error("truncated");
        const b = bytes[i++];
        value += (b & 0x7f) * scale;
        scale *= 128;
        if (b < 0x80) return value;
      }
    };
    while (i < bytes.length) {
      const key = varint(), number = Math.floor(key / 8), wire = key % 8;
      if (wire === 0) out.push([number, wire, varint()]);
      else if (wire === 1) { i += 8; }
      else if (wire === 5) { i += 4; }
      else if (wire === 2) {
        const length = varint();
        if (i + length > bytes.length) throw new Error("truncated");
        out.push([number, wire, bytes.subarray(i, i + length)]);
        i += length;
      } else throw new Error("wire type " + wire);
    }
    return out;
  }
  const first = (list, number) => { const f = list.find((x) => x[0] === number); return f ? f[2] : undefined; };
  const all = (list, number) => list.filter((x) => x[0] === number).map((x) => x[2]);
  const nested = (list, ...path) => {  // the value at a path of field numbers, or undefined
    let value = list;
    for (const [k, number] of path.entries()) {
      const found = first(value, number);
      if (found === undefined) return undefined;
      value = k < path.length - 1 ? fields(found) : found;
    }
    return value;
  };
  const seconds = (ns) => (ns === undefined ? null : ns / 1e9);

  function viewTime(state, timeline) {
    const response = fields(state);
    const active = first(response, 2);
    const recordings = all(response, 3).map(fields);
    const recording = recordings.find((r) => active !== undefined && text.decode(first(r, 1)) === text.decode(active))
      || recordings.find((r) => text.decode(first(r, 1) || new Uint8Array()).startsWith("Recording:"));
    if (!recording) return null;
    let newest = undefined;
    for (const entry of all(recording, 2).map(fields)) {
      const name = nested(entry, 1, 1);
      if (name !== undefined && text.decode(name) === timeline && first(entry, 3) !== undefined) {
        newest = nested(entry, 3, 2) ?? 0;  // proto3 leaves a zero out
      }
    }
    const current = first(recording, 3) && fields(first(recording, 3));
    const name = current && nested(current, 1, 1);
    let time = undefined;
    if (name !== undefined && text.decode(name) === timeline && first(current, 3) !== undefined) {
      time = nested(current, 3, 1) ?? 0;
    }
    return { time_s: seconds(time), newest_s: seconds(newest) };
  }

  setInterval(() => {
    const handle = window._handle;
    if (!handle || window.parent === window) return;
    let found = null;
    try {
      found = viewTime(handle.viewer_state(), KLFD_VIEW_TIME.timeline);
    } catch (error) {
      return;  // not started yet, or a state this decoder does not read: nothing to report
    }
    if (!found) return;
    for (const origin of KLFD_VIEW_TIME.framers) {
      window.parent.postMessage({ klfd: "view_time", timeline: KLFD_VIEW_TIME.timeline, ...found }, origin);
    }
  }, PERIOD_MS);
})();
