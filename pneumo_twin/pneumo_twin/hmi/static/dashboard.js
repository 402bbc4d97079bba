// pneumo-twin plant dashboard: connects to the hmi_bridge's Foxglove WebSocket
// (foxglove.websocket.v1), subscribes to /plant/energy, /<machine>/energy and every
// /<machine>/<unit>/cycle_report it advertises, decodes their CDR payloads with the advertised
// ros2msg schemas (cdr.js) and shows per unit the last E_c, E_r, air mass and power, with a
// sparkline of E_c per cycle. The same feed Foxglove reads; no other data path.
(function () {
  "use strict";

  var SPARK_CYCLES = 60;          // cycles shown in a sparkline
  var RECONNECT_MS = 2000;
  var REPORT = /^\/([A-Za-z0-9_]+)\/([A-Za-z0-9_]+)\/cycle_report$/;
  var MACHINE_ENERGY = /^\/([A-Za-z0-9_]+)\/energy$/;
  var PLANT_ENERGY = "/plant/energy";

  var state = {
    units: {},          // "machine/unit" -> {cycles: [{index, energy}], last: CycleReport}
    machines: {},       // machine -> {units: [unit names], energy: MachineEnergy}
    subscriptions: {},  // subscription id -> {topic, decoder}
    nextSubscription: 1,
    messages: 0
  };
  window.pneumoDashboard = state;   // for tests and curious users: the decoded state

  function wsUrl() {
    var given = new URLSearchParams(location.search).get("ws");
    if (given) { return given; }
    var meta = document.querySelector('meta[name="pneumo-ws-port"]');
    var port = meta && /^\d+$/.test(meta.content) ? meta.content : "8765";
    return "ws://" + (location.hostname || "127.0.0.1") + ":" + port;
  }

  function fmt(value, digits) {
    return (typeof value === "number" && isFinite(value)) ? value.toFixed(digits) : "\u2013";
  }

  function el(tag, attrs, text) {
    var node = document.createElement(tag);
    Object.keys(attrs || {}).forEach(function (k) { node.setAttribute(k, attrs[k]); });
    if (text !== undefined) { node.textContent = text; }
    return node;
  }

  function machineSection(machine) {
    var id = "machine-" + machine;
    var section = document.getElementById(id);
    if (section) { return section; }
    section = el("section", { id: id, "class": "machine", "data-machine": machine });
    var title = el("h2", {}, machine);
    title.appendChild(el("span", { "class": "machine-figures" }, ""));
    section.appendChild(title);
    section.appendChild(el("div", { "class": "units" }));
    document.getElementById("machines").appendChild(section);
    return section;
  }

  function row(table, labelHtml, cls, unit) {
    var tr = el("tr");
    var label = el("td");
    label.innerHTML = labelHtml;            // a fixed label of this file, with <sub>
    tr.appendChild(label);
    tr.appendChild(el("td", { "class": "num " + cls }, "\u2013"));
    tr.appendChild(el("td", { "class": "u" }, unit));
    table.appendChild(tr);
  }

  function unitCard(machine, unit) {
    var key = machine + "/" + unit;
    var card = document.querySelector('[data-unit="' + key + '"]');
    if (card) { return card; }
    card = el("div", { "class": "unit-card", "data-unit": key });
    var title = el("h3", {}, unit);
    title.appendChild(el("span", { "class": "cycle" }, "no cycle yet"));
    card.appendChild(title);
    var table = el("table");
    row(table, "E<sub>c</sub> per cycle", "ec", "J");
    row(table, "E<sub>r</sub> = E<sub>c</sub> / E<sub>ss</sub>", "er", "");
    row(table, "air mass per cycle", "mass", "g");
    row(table, "power", "power", "W");
    card.appendChild(table);
    var svg = document.createElementNS("http://www.w3.org/2000/svg", "svg");
    svg.setAttribute("class", "spark");
    svg.setAttribute("width", "280");
    svg.setAttribute("height", "44");
    svg.setAttribute("viewBox", "0 0 280 44");
    svg.appendChild(document.createElementNS("http://www.w3.org/2000/svg", "polyline"));
    card.appendChild(svg);
    card.appendChild(el("div", { "class": "spark-label" }, "no cycle yet"));
    machineSection(machine).querySelector(".units").appendChild(card);
    return card;
  }

  function drawSpark(card, cycles) {
    var shown = cycles.slice(-SPARK_CYCLES);
    var values = shown.map(function (c) { return c.energy; });
    var line = card.querySelector(".spark polyline");
    var lo = Math.min.apply(null, values), hi = Math.max.apply(null, values);
    card.querySelector(".spark-label").textContent = "E_c per cycle, cycles " +
      shown[0].index + "\u2013" + shown[shown.length - 1].index + ": " + fmt(lo, 1) +
      " to " + fmt(hi, 1) + " J";
    if (values.length < 2) { line.setAttribute("points", ""); return; }
    var span = hi - lo || Math.abs(hi) * 0.01 || 1;
    var step = 272 / Math.max(values.length - 1, 1);
    var points = values.map(function (v, i) {
      var x = 4 + i * step;
      var y = 40 - 36 * (v - lo) / span;
      return x.toFixed(1) + "," + y.toFixed(1);
    });
    line.setAttribute("points", points.join(" "));
  }

  function onCycleReport(machine, unit, msg) {
    var key = machine + "/" + unit;
    var entry = state.units[key] || (state.units[key] = { cycles: [], last: null });
    var known = entry.cycles.some(function (c) { return c.index === msg.cycle_index; });
    if (!known) {
      entry.cycles.push({ index: msg.cycle_index, energy: msg.energy });
      entry.cycles.sort(function (a, b) { return a.index - b.index; });
      if (entry.cycles.length > 10 * SPARK_CYCLES) { entry.cycles.shift(); }
    }
    if (entry.last && entry.last.cycle_index > msg.cycle_index) { return; }
    entry.last = msg;
    var card = unitCard(machine, unit);
    card.querySelector(".cycle").textContent = "cycle " + msg.cycle_index;
    card.querySelector(".ec").textContent = fmt(msg.energy, 2);
    card.querySelector(".er").textContent = fmt(msg.energy_ratio, 3);
    card.querySelector(".mass").textContent = fmt(msg.air_mass * 1e3, 4);
    card.querySelector(".power").textContent = fmt(msg.period > 0 ? msg.energy / msg.period : NaN, 1);
    drawSpark(card, entry.cycles);
  }

  function onMachineEnergy(msg) {
    var section = machineSection(msg.machine);
    (state.machines[msg.machine] || (state.machines[msg.machine] = {})).energy = msg;
    section.querySelector(".machine-figures").textContent =
      "machine cycle " + msg.cycle_index + ": " + fmt(msg.energy, 1) + " J in " +
      fmt(msg.period, 2) + " s, " + fmt(msg.average_power, 1) + " W";
  }

  function onPlantEnergy(msg) {
    state.plant = msg;
    document.getElementById("plant-power").textContent = fmt(msg.average_power, 1);
    document.getElementById("plant-kwh").textContent = fmt(msg.cumulative_energy_kwh, 5);
    document.getElementById("plant-mass").textContent = fmt(msg.cumulative_mass * 1e3, 2);
    document.getElementById("plant-per-hour").textContent = fmt(msg.energy_per_hour / 3.6e6, 3);
  }

  function handlerFor(topic) {
    var m = REPORT.exec(topic);
    if (m) {
      unitCard(m[1], m[2]);     // the unit shows as soon as it is advertised
      return function (msg) { onCycleReport(m[1], m[2], msg); };
    }
    if (topic === PLANT_ENERGY) { return onPlantEnergy; }
    if (MACHINE_ENERGY.test(topic)) { return onMachineEnergy; }
    return null;
  }

  function setStatus(text, cls) {
    var node = document.getElementById("connection");
    node.textContent = text;
    node.className = "status " + cls;
  }

  function connect() {
    var url = wsUrl();
    document.getElementById("ws-url").textContent = url;
    var ws = new WebSocket(url, ["foxglove.websocket.v1"]);
    ws.binaryType = "arraybuffer";
    state.subscriptions = {};
    ws.onopen = function () { setStatus("live", "connected"); };
    ws.onclose = function () {
      setStatus("disconnected, retrying", "closed");
      setTimeout(connect, RECONNECT_MS);
    };
    ws.onmessage = function (event) {
      if (typeof event.data === "string") {
        var msg = JSON.parse(event.data);
        if (msg.op === "advertise") {
          var subs = [];
          msg.channels.forEach(function (ch) {
            var handler = handlerFor(ch.topic);
            if (!handler || ch.encoding !== "cdr" || ch.schemaEncoding !== "ros2msg") { return; }
            var id = state.nextSubscription++;
            state.subscriptions[id] = { topic: ch.topic, handler: handler, channel: ch.id,
              decoder: new PneumoCdr.Decoder(ch.schemaName, ch.schema) };
            subs.push({ id: id, channelId: ch.id });
          });
          if (subs.length) { ws.send(JSON.stringify({ op: "subscribe", subscriptions: subs })); }
        } else if (msg.op === "unadvertise") {
          Object.keys(state.subscriptions).forEach(function (id) {
            if (msg.channelIds.indexOf(state.subscriptions[id].channel) >= 0) {
              delete state.subscriptions[id];
            }
          });
        }
        return;
      }
      var bytes = new Uint8Array(event.data);
      if (bytes[0] !== 1) { return; }                     // 1: message data
      var view = new DataView(event.data);
      var sub = state.subscriptions[view.getUint32(1, true)];
      if (!sub) { return; }
      state.messages += 1;
      sub.handler(sub.decoder.decode(bytes.subarray(13)));  // after opcode, id, timestamp
    };
  }

  connect();
})();
