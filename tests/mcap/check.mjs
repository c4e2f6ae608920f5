// An independent reader of capture's MCAP recordings: the MCAP
// library of the npm registry (@mcap/core) reads the file and validates its
// structure and CRCs, @foxglove/rosmsg + @foxglove/rosmsg2-serialization decode
// the CDR messages with the file's own ros2msg schemas, and the values are
// compared with the run's trajectory.csv.
//
//   node check.mjs RUN.mcap trajectory.csv planar|spatial
//
// Exit 0 when every check passes; prints "mcap check: N passed, M failed".
import { readFileSync } from "node:fs";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { parse as parseMessageDefinition } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { CdrReader } from "@foxglove/cdr";

const [mcapPath, csvPath, kind] = process.argv.slice(2);
if (!mcapPath || !csvPath || !["planar", "spatial"].includes(kind)) {
  console.error("usage: node check.mjs RUN.mcap trajectory.csv planar|spatial");
  process.exit(2);
}

let passed = 0;
let failed = 0;
function check(ok, what) {
  if (ok) {
    ++passed;
  } else {
    ++failed;
    console.error(`FAIL: ${what}`);
  }
}

// CRC-32 (ISO-HDLC), written here rather than taken from the writer or from @mcap/core.
const crcTable = new Uint32Array(256);
for (let i = 0; i < 256; ++i) {
  let c = i;
  for (let k = 0; k < 8; ++k) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
  crcTable[i] = c >>> 0;
}
function crc32(bytes) {
  let c = 0xffffffff;
  for (let i = 0; i < bytes.length; ++i) c = crcTable[(c ^ bytes[i]) & 0xff] ^ (c >>> 8);
  return (c ^ 0xffffffff) >>> 0;
}

// The CSV: header and rows of numbers.
const csvLines = readFileSync(csvPath, "utf8").split("\n").filter((l) => l.length > 0);
const columns = csvLines[0].split(",");
const col = Object.fromEntries(columns.map((c, i) => [c, i]));
const rows = csvLines.slice(1).map((l) => l.split(",").map(Number));
const n = columns.filter((c) => /^q\d+$/.test(c)).length;
const value = (row, name) => {
  if (!(name in col)) throw new Error(`trajectory.csv has no column ${name}`);
  return row[col[name]];
};

const bytes = new Uint8Array(readFileSync(mcapPath));
const readable = {
  size: async () => BigInt(bytes.byteLength),
  read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)),
};

// ---- indexed reading: footer, summary (its CRC is validated by Initialize), chunk CRCs
const reader = await McapIndexedReader.Initialize({ readable });
check(reader.header.profile === "ros2", `header profile "ros2", got "${reader.header.profile}"`);
check(reader.footer.summaryCrc !== 0, "the footer carries a summary CRC");
const dataEnd = Number(reader.dataEndOffset);
check(reader.dataSectionCrc === crc32(bytes.subarray(0, dataEnd)),
  `data section CRC ${reader.dataSectionCrc} = CRC32 of bytes [0, ${dataEnd})`);

const perRow = ["/joint_states", "/base_pose", "/ee_pose", "/reaction", "/tf"];
const expectedTypes = {
  "/robot_description": "std_msgs/msg/String",
  "/joint_states": "sensor_msgs/msg/JointState",
  "/base_pose": "geometry_msgs/msg/PoseStamped",
  "/ee_pose": "geometry_msgs/msg/PoseStamped",
  "/reaction": "geometry_msgs/msg/WrenchStamped",
  "/tf": "tf2_msgs/msg/TFMessage",
};
const channelByTopic = new Map();
const decoders = new Map();  // channel id -> MessageReader
for (const ch of reader.channelsById.values()) {
  channelByTopic.set(ch.topic, ch);
  const schema = reader.schemasById.get(ch.schemaId);
  check(ch.messageEncoding === "cdr", `${ch.topic}: message encoding cdr`);
  check(schema && schema.encoding === "ros2msg", `${ch.topic}: schema encoding ros2msg`);
  check(schema && schema.name === expectedTypes[ch.topic], `${ch.topic}: schema ${schema?.name}`);
  check(ch.metadata.has("offered_qos_profiles"), `${ch.topic}: offered_qos_profiles (ros2 profile)`);
  const definition = new TextDecoder().decode(schema.data);
  decoders.set(ch.id, new MessageReader(parseMessageDefinition(definition, { ros2: true })));
}
check(channelByTopic.size === 6 && Object.keys(expectedTypes).every((t) => channelByTopic.has(t)),
  `channels ${[...channelByTopic.keys()].join(" ")}`);
check(channelByTopic.get("/robot_description").metadata.get("offered_qos_profiles").includes("durability: 1"),
  "/robot_description offered as transient local");

// Statistics
const stats = reader.statistics;
check(stats !== undefined, "a Statistics record");
for (const topic of perRow)
  check(stats.channelMessageCounts.get(channelByTopic.get(topic).id) === BigInt(rows.length),
    `statistics: ${topic} has ${rows.length} messages (trajectory rows)`);
check(stats.channelMessageCounts.get(channelByTopic.get("/robot_description").id) === 1n, "statistics: one robot_description");
check(stats.messageCount === BigInt(5 * rows.length + 1), `statistics: ${5 * rows.length + 1} messages`);

// Metadata: the summary and the scenario
const metadata = new Map();
for await (const m of reader.readMetadata()) metadata.set(m.name, m.metadata);
const summary = metadata.get("capture.summary");
check(summary !== undefined && summary.has("outcome") && summary.has("max_abs_reaction_torque"),
  "metadata capture.summary with outcome, max_abs_reaction_torque");
check(metadata.get("capture.scenario")?.get("scenario.json")?.startsWith("{"), "metadata capture.scenario");

// Messages through the indexes, chunk CRCs validated
const messages = new Map(perRow.concat(["/robot_description"]).map((t) => [t, []]));
let lastTime = -1n;
let ordered = true;
for await (const msg of reader.readMessages({ validateCrcs: true })) {
  const topic = reader.channelsById.get(msg.channelId).topic;
  messages.get(topic).push(msg);
  if (msg.logTime < lastTime) ordered = false;
  lastTime = msg.logTime;
  check(msg.publishTime === msg.logTime, "publish_time = log_time");
}
check(ordered, "messages in log_time order");
for (const topic of perRow) check(messages.get(topic).length === rows.length, `${topic}: ${messages.get(topic).length} messages read`);

// Decoded as MessageReader.readMessage does (rosmsg2-serialization 2.0.4 has no lastReadHadTrailingBytes()),
// with our own CdrReader so that the bytes it consumed can be compared with the message's length.
const decode = (msg) => {
  const d = decoders.get(msg.channelId);
  const cdr = new CdrReader(msg.data);
  const value = d.readComplexType(d.rootDefinition, cdr);
  check(cdr.decodedBytes === msg.data.byteLength,
    `${reader.channelsById.get(msg.channelId).topic}: decoding used ${cdr.decodedBytes} of ${msg.data.byteLength} bytes (no trailing bytes)`);
  return value;
};
// rosmsg2-serialization 2.x decodes builtin_interfaces/Time (sec, nanosec on the wire) as { sec, nsec }.
const ns = (stamp) => BigInt(stamp.sec) * 1000000000n + BigInt(stamp.nsec);

const description = decode(messages.get("/robot_description")[0]).data;
check(description.includes("<robot") && messages.get("/robot_description")[0].logTime === 0n, "robot_description: a URDF at t = 0");

for (const [label, index] of [["first", 0], ["last", rows.length - 1]]) {
  const row = rows[index];
  const t = value(row, "t");
  const js = decode(messages.get("/joint_states")[index]);
  const base = decode(messages.get("/base_pose")[index]);
  const ee = decode(messages.get("/ee_pose")[index]);
  const wrench = decode(messages.get("/reaction")[index]);
  const tf = decode(messages.get("/tf")[index]);
  const logTime = messages.get("/joint_states")[index].logTime;
  check(Math.abs(Number(logTime) * 1e-9 - t) <= 1e-9, `${label} row: log_time ${logTime} ns is t = ${t} s`);
  for (const m of [js, base, ee, wrench, tf.transforms[0]]) check(ns(m.header.stamp) === logTime, `${label} row: header stamp = log_time`);
  check(js.name.length === n && js.name.every((s) => typeof s === "string" && s.length > 0), `${label} row: ${n} joint names`);
  for (let j = 1; j <= n; ++j) {
    check(js.position[j - 1] === value(row, `q${j}`), `${label} row: position[${j - 1}] = q${j}`);
    check(js.velocity[j - 1] === value(row, `dq${j}`), `${label} row: velocity[${j - 1}] = dq${j}`);
    check(js.effort[j - 1] === value(row, `tau${j}`), `${label} row: effort[${j - 1}] = tau${j}`);
  }
  check(base.header.frame_id === "world" && ee.header.frame_id === "world", `${label} row: poses in "world"`);
  check(wrench.header.frame_id === "base_com", `${label} row: wrench in "base_com"`);
  const frame = (id) => tf.transforms.find((x) => x.child_frame_id === id);
  check(tf.transforms.every((x) => x.header.frame_id === "world"), `${label} row: every /tf parent is "world"`);
  check(frame("base_com") !== undefined, `${label} row: /tf has base_com`);
  // Every URDF link of robot_description has a frame on /tf (rviz2 and Foxglove place its visuals there).
  const links = [...description.matchAll(/<link\s+name="([^"]+)"/g)].map((m) => m[1]);
  check(links.length > 0 && links.every((id) => frame(id) !== undefined), `${label} row: /tf has the ${links.length} URDF links`);
  check(tf.transforms.length === links.length + 2, `${label} row: /tf = URDF links + target + base_com`);
  if (kind === "planar") {
    check(base.pose.position.x === value(row, "base_x") && base.pose.position.y === value(row, "base_y"), `${label} row: base position`);
    const theta = 2 * Math.atan2(base.pose.orientation.z, base.pose.orientation.w);
    check(Math.abs(Math.atan2(Math.sin(theta - value(row, "base_theta")), Math.cos(theta - value(row, "base_theta")))) < 1e-12,
      `${label} row: base orientation is base_theta about z`);
    check(ee.pose.position.x === value(row, "ee_x") && ee.pose.position.y === value(row, "ee_y"), `${label} row: ee position`);
    check(wrench.wrench.force.x === value(row, "reaction_fx") && wrench.wrench.force.y === value(row, "reaction_fy") &&
      wrench.wrench.torque.z === value(row, "reaction_torque"), `${label} row: reaction force and torque`);
    const names = ["base", ...Array.from({ length: n }, (_, i) => `link_${i + 1}`), "end_effector", "target"];
    check(names.every((id) => frame(id) !== undefined), `${label} row: /tf has ${names.join(" ")}`);
    // The end-effector frame (placed by the writer's kinematics) is where the CSV's ee column is.
    const tip = frame("end_effector").transform.translation;
    check(Math.hypot(tip.x - value(row, "ee_x"), tip.y - value(row, "ee_y")) < 1e-9, `${label} row: /tf end_effector at (ee_x, ee_y)`);
    const tgt = frame("target").transform.translation;
    check(tgt.x === value(row, "target_x") && tgt.y === value(row, "target_y"), `${label} row: /tf target`);
    // Orientations about +z, computed here from the CSV as the writer does (angle = base_theta + q1 + ... + qi,
    // quaternion (cos(angle/2), 0, 0, sin(angle/2)) with w >= 0), compared to 4 ulp: V8's Math.cos and
    // glibc's cos are different libms and may round the same argument 1 ulp apart.
    const zQuat = (angle) => {
      let w = Math.cos(0.5 * angle), z = Math.sin(0.5 * angle);
      if (w < 0) w = -w, z = -z;
      return { x: 0, y: 0, z, w };
    };
    const close = (a, b) => Math.abs(a - b) <= 4 * Number.EPSILON * Math.max(1, Math.abs(b));
    const same = (a, b) => close(a.x, b.x) && close(a.y, b.y) && close(a.z, b.z) && close(a.w, b.w);
    let angle = value(row, "base_theta");
    angle += value(row, "q1");
    check(same(frame("link_1").transform.rotation, zQuat(angle)), `${label} row: /tf link_1 rotation is base_theta + q1 about z`);
    for (let j = 2; j <= n; ++j) angle += value(row, `q${j}`);
    check(same(ee.pose.orientation, zQuat(angle)), `${label} row: /ee_pose orientation is base_theta + q1 + ... + q${n} about z`);
  } else {
    check(base.pose.position.x === value(row, "base_x") && base.pose.position.y === value(row, "base_y") &&
      base.pose.position.z === value(row, "base_z"), `${label} row: base position`);
    check(base.pose.orientation.w === value(row, "base_qw") && base.pose.orientation.x === value(row, "base_qx") &&
      base.pose.orientation.y === value(row, "base_qy") && base.pose.orientation.z === value(row, "base_qz"), `${label} row: base orientation`);
    check(ee.pose.position.x === value(row, "ee_x") && ee.pose.position.y === value(row, "ee_y") &&
      ee.pose.position.z === value(row, "ee_z"), `${label} row: ee position`);
    check(wrench.wrench.force.x === value(row, "reaction_fx") && wrench.wrench.force.z === value(row, "reaction_fz") &&
      wrench.wrench.torque.x === value(row, "reaction_tx") && wrench.wrench.torque.z === value(row, "reaction_tz"),
      `${label} row: reaction force and moment`);
    const tgt = frame("target").transform.translation;
    check(tgt.x === value(row, "target_x") && tgt.z === value(row, "target_z"), `${label} row: /tf target`);
    const rot = frame(links[0]).transform.rotation;  // the first URDF link: the base body
    check(rot.w === value(row, "base_qw") && rot.x === value(row, "base_qx") && rot.y === value(row, "base_qy") &&
      rot.z === value(row, "base_qz"), `${label} row: /tf ${links[0]} rotation = base_q*`);
    // A POSITION run's CSV has no end-effector orientation: /ee_pose carries the end-effector frame's
    // (forward kinematics), so it must be a unit quaternion and one of the /tf rotations, bit for bit.
    const o = ee.pose.orientation;
    if ("ee_qw" in col) {
      check(o.w === value(row, "ee_qw") && o.x === value(row, "ee_qx") && o.y === value(row, "ee_qy") &&
        o.z === value(row, "ee_qz"), `${label} row: /ee_pose orientation = ee_q*`);
    } else {
      check(Math.abs(Math.hypot(o.x, o.y, o.z, o.w) - 1) < 1e-12 &&
        tf.transforms.some((x) => x.transform.rotation.x === o.x && x.transform.rotation.y === o.y &&
          x.transform.rotation.z === o.z && x.transform.rotation.w === o.w),
        `${label} row: /ee_pose orientation is a unit quaternion and a /tf frame's rotation`);
    }
  }
}

// ---- stream reading: the same file from its first byte, in pieces, CRCs validated
const stream = new McapStreamReader({ validateCrcs: true });
const streamCounts = new Map();
let streamDataEnd;
for (let offset = 0; offset < bytes.byteLength; offset += 65536) {
  stream.append(bytes.subarray(offset, Math.min(bytes.byteLength, offset + 65536)));
  for (let record; (record = stream.nextRecord()); ) {
    if (record.type === "Message") streamCounts.set(record.channelId, (streamCounts.get(record.channelId) ?? 0) + 1);
    if (record.type === "DataEnd") streamDataEnd = record;
  }
}
check(stream.done(), "McapStreamReader reached the footer and trailing magic");
check(streamDataEnd?.dataSectionCrc === reader.dataSectionCrc, "McapStreamReader: the same Data End");
for (const topic of perRow)
  check(streamCounts.get(channelByTopic.get(topic).id) === rows.length, `McapStreamReader: ${topic} has ${rows.length} messages`);

console.log(`${mcapPath}: ${bytes.byteLength} bytes, ${rows.length} rows, ${stats.messageCount} messages, ` +
  `${reader.chunkIndexes.length} chunks, ${channelByTopic.size} channels`);
console.log(`mcap check: ${passed} passed, ${failed} failed`);
process.exit(failed === 0 ? 0 : 1);
