// A small ROS 2 message decoder for the browser: parses the ros2msg schema text that the bridge
// advertises with each channel and reads CDR (XCDR1, little or big endian) payloads with it.
// No dependency; enough for the twin's messages (primitives, strings, nested types, fixed and
// variable arrays). Exposes window.PneumoCdr = { parseSchema, Decoder }.
(function (global) {
  "use strict";

  var PRIMITIVE_SIZE = {
    bool: 1, byte: 1, char: 1, int8: 1, uint8: 1, int16: 2, uint16: 2, int32: 4, uint32: 4,
    int64: 8, uint64: 8, float32: 4, float64: 8
  };
  var SEPARATOR = /^={10,}\s*$/;

  // "pkg/Type" or "pkg/msg/Type" -> "pkg/msg/Type"; a bare "Type" is of `pkg`.
  function fullName(name, pkg) {
    if (name === "Header") { return "std_msgs/msg/Header"; }
    var parts = name.split("/");
    if (parts.length === 1) { return pkg + "/msg/" + name; }
    if (parts.length === 2) { return parts[0] + "/msg/" + parts[1]; }
    return name;
  }

  // One .msg text -> [{name, type, array: null | -1 (sequence) | N (fixed)}], constants skipped.
  function parseFields(text, pkg) {
    var fields = [];
    text.split("\n").forEach(function (raw) {
      var line = raw.replace(/#.*$/, "").trim();
      if (!line) { return; }
      var m = /^([A-Za-z0-9_\/]+)(<=\d+)?(\[(<=)?(\d*)\])?\s+([A-Za-z0-9_]+)\s*(=)?/.exec(line);
      if (!m || m[7]) { return; }           // not a field, or a constant (NAME=value)
      var type = m[1];
      var array = null;
      if (m[3]) { array = (m[5] && !m[4]) ? parseInt(m[5], 10) : -1; }
      if (type === "time") { type = "builtin_interfaces/msg/Time"; }
      if (type === "duration") { type = "builtin_interfaces/msg/Duration"; }
      if (!(type in PRIMITIVE_SIZE) && type !== "string" && type !== "wstring") {
        type = fullName(type, pkg);
      }
      fields.push({ name: m[6], type: type, array: array });
    });
    return fields;
  }

  // A full ros2msg definition (root type, then "====" / "MSG: pkg/Type" sections) ->
  // {root: "pkg/msg/Type", types: {name: fields}}.
  function parseSchema(rootName, text) {
    var root = fullName(rootName, rootName.split("/")[0]);
    var types = {};
    var current = root;
    var lines = [];
    function flush() {
      types[current] = parseFields(lines.join("\n"), current.split("/")[0]);
      lines = [];
    }
    text.split("\n").forEach(function (line) {
      if (SEPARATOR.test(line)) { flush(); current = null; return; }
      var msg = /^MSG:\s*(\S+)/.exec(line);
      if (msg && current === null) { current = fullName(msg[1], msg[1].split("/")[0]); return; }
      lines.push(line);
    });
    if (current !== null) { flush(); }
    return { root: root, types: types };
  }

  function Reader(bytes) {
    this.view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    this.bytes = bytes;
    this.little = (bytes[1] & 1) === 1;       // encapsulation: 0x0001 CDR_LE, 0x0000 CDR_BE
    this.offset = 4;                          // alignment counts from after the 4-byte header
  }
  Reader.prototype.align = function (size) {
    var rel = this.offset - 4;
    var pad = (size - (rel % size)) % size;
    this.offset += pad;
  };
  Reader.prototype.primitive = function (type) {
    var size = PRIMITIVE_SIZE[type];
    this.align(size);
    var v = this.view, o = this.offset, le = this.little, value;
    switch (type) {
      case "bool": value = v.getUint8(o) !== 0; break;
      case "byte": case "char": case "uint8": value = v.getUint8(o); break;
      case "int8": value = v.getInt8(o); break;
      case "int16": value = v.getInt16(o, le); break;
      case "uint16": value = v.getUint16(o, le); break;
      case "int32": value = v.getInt32(o, le); break;
      case "uint32": value = v.getUint32(o, le); break;
      case "int64": value = Number(v.getBigInt64(o, le)); break;
      case "uint64": value = Number(v.getBigUint64(o, le)); break;
      case "float32": value = v.getFloat32(o, le); break;
      case "float64": value = v.getFloat64(o, le); break;
      default: throw new Error("unknown primitive " + type);
    }
    this.offset += size;
    return value;
  };
  Reader.prototype.string = function () {
    var length = this.primitive("uint32");    // bytes, terminating NUL included
    var start = this.offset;
    this.offset += length;
    var end = length > 0 ? start + length - 1 : start;
    return new TextDecoder("utf-8").decode(this.bytes.subarray(start, end));
  };

  function Decoder(rootName, schemaText) {
    var parsed = parseSchema(rootName, schemaText);
    this.root = parsed.root;
    this.types = parsed.types;
  }
  Decoder.prototype.one = function (reader, type) {
    if (type in PRIMITIVE_SIZE) { return reader.primitive(type); }
    if (type === "string" || type === "wstring") { return reader.string(); }
    var fields = this.types[type];
    if (!fields) { throw new Error("type " + type + " is not in the schema"); }
    var out = {};
    for (var i = 0; i < fields.length; i++) {
      var f = fields[i];
      if (f.array === null) {
        out[f.name] = this.one(reader, f.type);
      } else {
        var n = f.array >= 0 ? f.array : reader.primitive("uint32");
        var list = new Array(n);
        for (var k = 0; k < n; k++) { list[k] = this.one(reader, f.type); }
        out[f.name] = list;
      }
    }
    return out;
  };
  // CDR bytes (Uint8Array, encapsulation header first) -> a plain object.
  Decoder.prototype.decode = function (bytes) {
    return this.one(new Reader(bytes), this.root);
  };

  global.PneumoCdr = { parseSchema: parseSchema, Decoder: Decoder };
  if (typeof module !== "undefined") { module.exports = global.PneumoCdr; }
})(typeof window !== "undefined" ? window : globalThis);
