// pushsafe rig console: renders /api/state and records outcomes through the JSON API.
// Everything the server sends is written with textContent (a note can hold any text).
//
// The page is a list of sections. Each is an object registered with rig.addSection({...}):
//   render(state)       draws it from a /api/state document (called after every refresh);
//   setBusy(on, state)  optional: disable its buttons while a request is in flight.
// To add one: put its <section> in index.html (with data-needs-state hidden if it shows only
// once a state has arrived) and register it here, or in another file of
// static/ loaded after this one (<script src="/NAME.js" defer>; every file of static/ is
// served). rig.call(method, url, body) talks to the API with the tab's token; rig.render(doc)
// draws a state the API answered; rig.say(text, kind) shows a message; rig.refresh()
// re-reads the state; rig.el and rig.fmt build elements and numbers. upload.js (the log
// upload and what was learned from it) is such a file.
//
// The learning runs in the server's background: while a state says learning.running, the
// page reads the state again every LEARNING_POLL_MS until the run is done (else every 10 s).
"use strict";

window.pushsafeRig = (function () {
  const TOKEN_KEY = "pushsafe-rig-token";
  const LEARNING_POLL_MS = 1000;
  const sections = [];
  let state = null;
  let busy = false;
  let poll = null;  // the quick re-read while the server learns

  const $ = (id) => document.getElementById(id);

  function fmt(v, digits) {
    return v === null || v === undefined ? "–" : Number(v).toFixed(digits);
  }

  function el(tag, text, cls) {
    const e = document.createElement(tag);
    if (text !== undefined && text !== null) e.textContent = String(text);
    if (cls) e.className = cls;
    return e;
  }

  function say(text, kind) {
    const m = $("message");
    m.textContent = text || "";
    m.className = "message " + (kind || "");
    m.hidden = !text;
  }

  // -- the token: from the link's #token=..., or pasted into the page; kept for this tab ----
  function token() {
    return sessionStorage.getItem(TOKEN_KEY);
  }

  function tokenFrom(text) {
    const t = String(text || "").trim();
    const at = t.indexOf("#");
    if (at < 0) return t;
    return new URLSearchParams(t.slice(at + 1)).get("token") || "";
  }

  function takeTokenFromHash() {
    const t = tokenFrom(window.location.hash);
    if (window.location.hash) history.replaceState(null, "", window.location.pathname);
    if (!t) return false;
    sessionStorage.setItem(TOKEN_KEY, t);
    return true;
  }

  function askForToken(why) {
    $("token-section").hidden = false;
    $("token-why").textContent = why;
    if (!state) $("campaign-status").textContent = "token needed";
  }

  async function call(method, url, body, accept) {
    const headers = { Accept: accept || "application/json" };
    if (body !== undefined) headers["Content-Type"] = "application/json";
    const t = token();
    if (t) headers["X-Pushsafe-Token"] = t;
    const r = await fetch(url, {
      method, headers, body: body === undefined ? undefined : JSON.stringify(body),
      cache: "no-store", credentials: "same-origin",
    });
    if (r.status === 401) {
      askForToken(t ? "The token this tab holds is not this console's: paste the right one."
        : "This console is guarded by a token: paste it (or the whole link pushsafe rig printed).");
    }
    if (accept && r.ok) return { status: r.status, doc: null, blob: await r.blob() };
    let doc = null;
    try { doc = await r.json(); } catch (e) { doc = { error: `HTTP ${r.status}` }; }
    return { status: r.status, doc };
  }

  // -- state and sections ------------------------------------------------------------------
  function addSection(section) {
    sections.push(section);
    if (state) section.render(state);
  }

  function setBusy(on) {
    busy = on;
    for (const s of sections) if (s.setBusy) s.setBusy(on, state);
  }

  function render(s) {
    state = s;
    $("token-section").hidden = true;
    for (const e of document.querySelectorAll("[data-needs-state]")) e.hidden = false;
    for (const section of sections) section.render(s);
    setBusy(false);
    clearTimeout(poll);
    poll = s.learning && s.learning.running ? setTimeout(refresh, LEARNING_POLL_MS) : null;
  }

  async function refresh() {
    if (busy) return;  // the request in flight renders its answer (and polls again if learning)
    try {
      const { status, doc } = await call("GET", "/api/state");
      if (status === 200) render(doc);
      else if (status === 401) say("");  // the token section says what to do
      else say(doc.error || `HTTP ${status}`, "error");
    } catch (e) {
      say("The console server does not answer; records shown may be old.", "error");
    }
  }

  function start() {
    takeTokenFromHash();
    window.addEventListener("hashchange", () => {
      if (takeTokenFromHash()) { say(""); refresh(); }
    });
    $("token-form").addEventListener("submit", (e) => {
      e.preventDefault();
      const t = tokenFrom($("token").value);
      if (!t) return;
      sessionStorage.setItem(TOKEN_KEY, t);
      $("token").value = "";
      say("");
      refresh();
    });
    refresh();
    setInterval(refresh, 10000);
  }

  document.addEventListener("DOMContentLoaded", start);
  return {
    addSection, call, el, fmt, refresh, render, say, setBusy,
    get state() { return state; },
    get busy() { return busy; },
  };
})();

// -- the header: platform and campaign status ----------------------------------------------
window.pushsafeRig.addSection({
  render(s) {
    const $ = (id) => document.getElementById(id);
    $("platform").textContent = `— ${s.platform}`;
    const st = $("campaign-status");
    st.textContent = s.stopped ? "stopped" : s.finished ? "finished" : `running · ${s.records} recorded`;
    st.className = "pill " + (s.stopped ? "pill-stopped" : s.finished ? "pill-done" : "pill-run");
  },
});

// -- the next case: set-points and the record buttons ---------------------------------------
(function (rig) {
  const $ = (id) => document.getElementById(id);
  const { el, fmt } = rig;

  function pfailText(p) {
    if (!p) return "–";
    return `${p.failures}/${p.samples} (${fmt(p.ci95[0], 2)}–${fmt(p.ci95[1], 2)})`;
  }
  rig.pfailText = pfailText;

  function render(s) {
    const n = s.next;
    $("next-body").hidden = !n;
    $("no-next").hidden = !!n;
    if (!n) {
      $("no-next").textContent = s.stopped
        ? "The campaign is stopped: a case failed, and by the stop rule nothing riskier is flown."
        : "Every case of the plan is done.";
      return;
    }
    const risk = n.risk === null ? "" : `, λ = ${fmt(n.risk, 2)}`;
    $("next-case").textContent =
      `Case ${n.order}: β₀ = ${n.beta_deg}°, φ₀ = ${n.phi_deg}° — ${n.zone.replace(/_/g, " ")} zone${risk}`;
    $("next-case").className = "case zone-" + n.zone;
    const L = s.learning;
    $("next-learning").hidden = !(L && L.running);
    $("next-learning").textContent = L && L.running
      ? `Learning from ${L.learning_from} flown case(s)… The next case and its abort level may ` +
        "change when it is done: wait for it before flying." : "";
    const g = s.guard;
    $("guard-line").textContent = g.on
      ? `Guard: ${n.guard_text} · ${n.ramp_text}` : `No guard (the paper's procedure) · ${n.ramp_text}`;
    $("guard-line").className = g.on ? "guard" : "guard off";
    $("btn-aborted").hidden = !g.on;
    $("reached-label").hidden = !g.on;
    $("reached").max = String(n.phi_deg);
    const dl = $("setpoints");
    dl.replaceChildren();
    const rows = [
      ["Roll reference φ_ref", `${fmt(n.phi_ref_deg, 2)}°`],
      ["Joint lock angle α₀", `${fmt(n.alpha_deg, 2)}°`],
      ["Expected force f_e", `${fmt(n.f_e_n, 2)} N`],
      ["Total thrust T_sum", `${fmt(n.t_sum_n, 2)} N`],
    ];
    if (n.p_failure) rows.push(["P(failure), simulated", pfailText(n.p_failure)]);
    for (const [k, v] of rows) {
      const d = el("div", null, k.startsWith("P(failure)") ? "sp sp-small" : "sp");
      d.append(el("dt", k), el("dd", v));
      dl.append(d);
    }
    const rotors = $("rotors");
    rotors.replaceChildren();
    (n.rotor_share_of_t_max || []).forEach((share, i) => {
      const row = el("div", null, "rotor");
      const bar = el("span", null, "bar");
      const fill = el("span", null, share > 1 ? "fill over" : share > s.settings.eta ? "fill high" : "fill");
      fill.style.width = `${Math.min(100, 100 * share)}%`;
      bar.append(fill);
      row.append(el("span", `rotor ${n.rotor_labels[i]}`, "lab"), bar,
        el("span", `${fmt(100 * share, 0)} %`, "val"));
      rotors.append(row);
    });
    const differs = n.model_zone && n.model_zone !== n.zone
      ? ` The model puts this case in the ${n.model_zone} zone; the plan follows ${s.zones}.` : "";
    $("setpoint-note").textContent = (n.setpoint_note || "") + differs;
  }

  function setBusy(on, s) {
    for (const id of ["btn-success", "btn-failed", "btn-aborted"]) $(id).disabled = on;
    $("btn-undo").disabled = on || !s || s.records === 0;
  }

  async function recordOutcome(outcome) {
    const s = rig.state;
    if (rig.busy || !s || !s.next) return;
    const n = s.next;
    const label = `β₀ = ${n.beta_deg}°, φ₀ = ${n.phi_deg}°`;
    if (outcome === "failed" &&
        !window.confirm(`Record FAILED for ${label}? By the stop rule no riskier case is flown.`)) {
      return;
    }
    const body = { beta_deg: n.beta_deg, phi_deg: n.phi_deg, outcome };
    const f = $("force").value.trim();
    if (f !== "") {
      const v = Number(f);
      if (!Number.isFinite(v) || v < 0) { rig.say("Measured force: a number of newtons, ≥ 0.", "error"); return; }
      body.f_measured_n = v;
    }
    const note = $("note").value.replace(/[\r\n\t]+/g, " ").trim();
    if (note) body.note = note;
    const r = $("reached").value.trim();
    if (outcome === "aborted") {
      const v = Number(r);
      if (r === "" || !Number.isFinite(v) || v < 0 || v > n.phi_deg) {
        rig.say(`Roll reached when the guard aborted: a number of degrees, 0 to φ₀ = ${n.phi_deg}°.`, "error");
        return;
      }
      body.aborted_at_phi_deg = v;
    }
    rig.setBusy(true);
    if (s.learning && s.learning.running) {
      rig.say("Recording: waiting for the learning under way, then checking the case against it…");
    }
    try {
      const { status, doc } = await rig.call("POST", "/api/outcomes", body);
      rig.setBusy(false);
      if (status === 201) {
        $("force").value = "";
        $("note").value = "";
        $("reached").value = "";
        const at = outcome === "aborted" ? ` at φ = ${body.aborted_at_phi_deg}°` : "";
        rig.say(`Recorded ${outcome}${at} for ${label}.`, "ok");
        rig.render(doc);
      } else {
        rig.say(doc.error || `HTTP ${status}`, "error");
        if (status !== 503) rig.refresh();  // 503: the file cannot keep records; keep saying so
      }
    } catch (e) {
      rig.setBusy(false);
      rig.say("Not recorded: the console server does not answer. Try again.", "error");
    }
  }

  async function undo() {
    const s = rig.state;
    if (rig.busy || !s || !s.last) return;
    const l = s.last;
    if (!window.confirm(`Undo the last record: ${l.outcome} for β₀ = ${l.beta_deg}°, φ₀ = ${l.phi_deg}°?`)) return;
    rig.setBusy(true);
    try {
      const { status, doc } = await rig.call("DELETE", "/api/outcomes/last");
      rig.setBusy(false);
      if (status === 200) {
        rig.say("Last record undone (it stays in the file's history).", "ok");
        rig.render(doc);
      } else rig.say(doc.error || `HTTP ${status}`, "error");
    } catch (e) {
      rig.setBusy(false);
      rig.say("Not undone: the console server does not answer.", "error");
    }
  }

  document.addEventListener("DOMContentLoaded", () => {
    $("btn-success").addEventListener("click", () => recordOutcome("success"));
    $("btn-aborted").addEventListener("click", () => recordOutcome("aborted"));
    $("btn-failed").addEventListener("click", () => recordOutcome("failed"));
    $("btn-undo").addEventListener("click", undo);
    $("record").addEventListener("submit", (e) => e.preventDefault());
  });
  rig.addSection({ render, setBusy });
})(window.pushsafeRig);

// -- the plan: every case, its zone, P(failure), status and record; outcomes.csv --------------
(function (rig) {
  const $ = (id) => document.getElementById(id);
  const { el, fmt } = rig;

  // an abort level as the server words it: 0.93, 0.874 (three decimals at most)
  function levelText(v) { return String(Math.round(v * 1000) / 1000); }

  function render(s) {
    $("zones").textContent = `Zones: ${s.zones}. Set-points: model = ${s.settings.model}, ` +
      `rotors = ${s.settings.rotors}, eta = ${s.settings.eta}.`;
    $("pfail-model").textContent = s.p_failure_model
      ? `P(failure) is simulated, not measured: ${s.p_failure_model}.` : "";
    // where rows stack (narrow screens) each value shows its column's short name
    const labels = Array.from($("plan").tHead.rows[0].cells, (th) => th.dataset.short ?? th.textContent);
    $("plan").classList.toggle("no-guard", !s.guard.on);
    const body = $("plan").tBodies[0];
    body.replaceChildren();
    for (const c of s.cases) {
      const tr = el("tr");
      tr.dataset.beta = c.beta_deg;
      tr.dataset.phi = c.phi_deg;
      tr.dataset.outcome = c.outcome;
      if (s.next && c.beta_deg === s.next.beta_deg && c.phi_deg === s.next.phi_deg) {
        tr.className = "is-next";
      }
      const cells = [
        c.order ?? "", c.beta_deg, c.phi_deg, c.zone.replace(/_/g, " "), c.risk === null ? "" : fmt(c.risk, 2),
        c.p_failure ? rig.pfailText(c.p_failure) : "",
        c.status + (c.aborted_at_phi_deg === null ? "" : ` at φ = ${c.aborted_at_phi_deg}°`),
        c.guard_level === null ? "" : levelText(c.guard_level),
        c.f_measured_n === null ? "" : fmt(c.f_measured_n, 2), c.record_note || c.note || "",
      ];
      cells.forEach((v, i) => {
        const td = el("td", v, "c-" + i);
        td.dataset.label = labels[i];
        if (i === 3) td.classList.add("zone-" + c.zone);
        if (i === 6) td.classList.add("status", "status-" + String(c.outcome).replace(/_.*/, ""));
        tr.append(td);
      });
      body.append(tr);
    }
  }

  // a plain link cannot carry the token header: fetch the file, then hand it to the browser
  function download(name) {
    return async (e) => {
      e.preventDefault();
      try {
        const { status, doc, blob } = await rig.call("GET", `/api/${name}`, undefined, "text/csv");
        if (!blob) { rig.say(doc.error || `HTTP ${status}`, "error"); return; }
        const a = el("a");
        a.href = URL.createObjectURL(blob);
        a.download = name;
        document.body.append(a);
        a.click();
        a.remove();
        setTimeout(() => URL.revokeObjectURL(a.href), 10000);
      } catch (err) {
        rig.say(`${name}: the console server does not answer.`, "error");
      }
    };
  }

  document.addEventListener("DOMContentLoaded", () => {
    $("csv").addEventListener("click", download("outcomes.csv"));
    $("plan-csv").addEventListener("click", download("plan.csv"));
  });
  rig.addSection({ render });
})(window.pushsafeRig);
