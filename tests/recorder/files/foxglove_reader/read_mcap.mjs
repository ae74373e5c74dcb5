// Reads one MCAP file as Foxglove does (@mcap/core, @foxglove/rosmsg,
// @foxglove/rosmsg2-serialization): every message is decoded with the
// schema written in the file. Prints JSON: message counts per topic, the
// /events messages, the last /beans message and each channel's
// offered_qos_profiles durability.
import { readFileSync } from "node:fs";
import { McapIndexedReader } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { decompress } from "fzstd";

const bytes = readFileSync(process.argv[2]);
const readable = {
  size: async () => BigInt(bytes.length),
  read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)),
};
const reader = await McapIndexedReader.Initialize({
  readable,
  decompressHandlers: { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) },
});
const decoders = new Map();
const durability = {};
for (const [id, channel] of reader.channelsById) {
  const schema = reader.schemasById.get(channel.schemaId);
  decoders.set(id, new MessageReader(parse(new TextDecoder().decode(schema.data), { ros2: true })));
  const qos = channel.metadata.get("offered_qos_profiles") ?? "";
  durability[channel.topic] = (qos.match(/durability: (\w+)/) ?? [null, null])[1];
}
const counts = {};
const events = [];
let beans = null;
for await (const message of reader.readMessages()) {
  const topic = reader.channelsById.get(message.channelId).topic;
  const decoded = decoders.get(message.channelId).readMessage(message.data);
  counts[topic] = (counts[topic] ?? 0) + 1;
  if (topic === "/events") events.push(decoded);
  if (topic === "/beans") beans = decoded;
}
console.log(JSON.stringify({ counts, events, beans, durability }, (_, v) => (typeof v === "bigint" ? Number(v) : v)));
