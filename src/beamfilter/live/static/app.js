// beamfilter live dashboard: fetches the plan once, then follows the watcher's state over
// server-sent events. Read-only: it only ever issues GET requests.
"use strict";
(function () {
  const token = new URLSearchParams(window.location.search).get("token");
  const withToken = (path) => token ? path + (path.includes("?") ? "&" : "?") +
    "token=" + encodeURIComponent(token) : path;
  const $ = (id) => document.getElementById(id);
  let regions = [];

  function text(el, value) { el.textContent = value; }

  function cell(row, value) {
    const td = document.createElement("td");
    td.textContent = value === null || value === undefined ? "" : String(value);
    row.appendChild(td);
  }

  function highlight(possible) {
    const set = new Set(possible);
    for (const path of regions) {
      path.classList.toggle("possible", set.has(path.dataset.region));
    }
  }

  function render(s) {
    text($("title"), s.title || "beamfilter");
    text($("source"), s.source + (s.finished ? " (finished)" : "") +
      (s.source_status ? " · " + s.source_status : ""));
    highlight(s.possible);
    const chips = $("possible");
    chips.replaceChildren();
    for (const id of s.possible) {
      const span = document.createElement("span");
      span.className = "chip";
      span.dataset.region = id;
      span.textContent = id;
      chips.appendChild(span);
    }
    text($("sequences"), s.sequences_text + (s.segment_start ? " (since event " +
      s.segment_start + ")" : ""));
    const verdict = $("consistent");
    verdict.className = s.consistent ? "ok" : "bad";
    const gaps = s.gaps_total || 0;
    const withGaps = gaps ? ", with " + gaps + (gaps === 1 ? " gap" : " gaps") : "";
    text(verdict, (s.consistent ? "consistent" : "inconsistent: " + s.impossible +
      " impossible event(s)") + withGaps);
    text($("events-count"), String(s.events));
    text($("rejected-count"), String(s.rejected));
    text($("duplicates-count"), String(s.duplicates));
    const lastGap = (s.gaps || []).slice(-1)[0];
    text($("gaps-count"), String(gaps) + (lastGap ? " (last: " + lastGap.source + " seq " +
      lastGap.first + " .. " + lastGap.last + ")" : ""));
    text($("quarantined-count"), String(s.quarantined || 0));
    text($("rate"), s.rate ? s.rate.toFixed(0) + " events/s" : "—");
    $("impossible-card").hidden = s.consistent;
    text($("policy"), "policy: " + s.policy + (s.policy === "reset" ?
      " (restart from anywhere after an impossible event)" : " (ignore the impossible event)"));
    const imp = $("impossible");
    imp.replaceChildren();
    for (const e of s.impossible_events) {
      const li = document.createElement("li");
      li.textContent = "event " + (e.id ?? e.index) + ": " + e.observation +
        " impossible from {" + e.before.join(", ") + "}";
      imp.appendChild(li);
    }
    const body = $("latest").tBodies[0];
    body.replaceChildren();
    for (const e of s.latest.slice(-20).reverse()) {
      const row = document.createElement("tr");
      if (e.flag) row.className = "flagged";
      cell(row, e.id); cell(row, e.observation); cell(row, e.seq); cell(row, e.position);
      cell(row, (e.possible || []).join(" "));
      body.appendChild(row);
    }
    const rej = $("rejected").tBodies[0];
    rej.replaceChildren();
    for (const r of s.latest_rejected.slice().reverse()) {
      const row = document.createElement("tr");
      cell(row, r.position); cell(row, r.raw); cell(row, r.reason);
      rej.appendChild(row);
    }
    const extras = s.extras || {};
    const keys = Object.keys(extras);
    $("extras-card").hidden = keys.length === 0;
    const dl = $("extras");
    dl.replaceChildren();
    for (const k of keys) {
      const dt = document.createElement("dt");
      dt.textContent = k;
      const dd = document.createElement("dd");
      dd.textContent = typeof extras[k] === "string" ? extras[k] : JSON.stringify(extras[k]);
      dl.append(dt, dd);
    }
    renderDevices(s.devices);
    document.body.dataset.version = String(s.version);
  }

  // smart-home devices (watch --devices): availability, state and counts per device
  function renderDevices(devices) {
    let card = $("devices-card");
    if (!devices) { if (card) card.hidden = true; return; }
    if (!card) {
      card = document.createElement("div");
      card.className = "card";
      card.id = "devices-card";
      const h = document.createElement("h2");
      h.textContent = "Devices";
      const table = document.createElement("table");
      table.id = "devices";
      const head = table.createTHead().insertRow();
      for (const col of ["device", "beam", "availability", "state", "crossings",
        "repeats", "flaps"]) {
        const th = document.createElement("th");
        th.textContent = col;
        head.appendChild(th);
      }
      table.createTBody();
      card.append(h, table);
      $("lists").prepend(card);
    }
    card.hidden = false;
    const body = $("devices").tBodies[0];
    body.replaceChildren();
    const now = Date.now() / 1000;
    for (const d of devices) {
      const row = document.createElement("tr");
      row.dataset.device = d.name;
      if (d.availability === "offline") row.className = "flagged";
      cell(row, d.name); cell(row, d.beam); cell(row, d.availability);
      cell(row, d.state === null ? "—" : d.state + (d.since ? " for " +
        Math.max(0, now - d.since).toFixed(0) + " s" : ""));
      cell(row, d.crossings); cell(row, d.unchanged); cell(row, d.flaps);
      body.appendChild(row);
    }
  }

  // the stream sends the whole state once, then only the keys that changed
  let current = null;

  function follow() {
    const es = new EventSource(withToken("/api/stream"));
    es.addEventListener("state", (msg) => {
      const link = $("link");
      link.className = "status up";
      text(link, "live");
      current = JSON.parse(msg.data);
      render(current);
    });
    es.addEventListener("delta", (msg) => {
      if (current === null) return;  // a delta before its state: wait for the next state
      Object.assign(current, JSON.parse(msg.data));
      render(current);
    });
    es.onerror = () => {
      const link = $("link");
      link.className = "status down";
      text(link, "reconnecting…");
    };
  }

  fetch(withToken("/plan.svg"), { credentials: "same-origin" })
    .then((r) => r.ok ? r.text() : Promise.reject(new Error(r.status + " " + r.statusText)))
    .then((svg) => {
      const box = $("plan");
      box.classList.remove("muted");
      box.innerHTML = svg;
      regions = Array.from(box.querySelectorAll("path.region"));
      return fetch(withToken("/api/state"), { credentials: "same-origin" });
    })
    .then((r) => r.json())
    .then((s) => { render(s); follow(); })
    .catch((err) => { text($("plan"), "could not load the dashboard: " + err); });
})();
