// pushsafe rig console: renders /api/state and records outcomes through the JSON API.
// Everything the server sends is written with textContent (a note can hold any text).
"use strict";

(function () {
  const TOKEN_KEY = "pushsafe-rig-token";
  const hash = new URLSearchParams(window.location.hash.slice(1));
  if (hash.get("token")) {
    sessionStorage.setItem(TOKEN_KEY, hash.get("token"));
    history.replaceState(null, "", window.location.pathname);
  }
  const token = sessionStorage.getItem(TOKEN_KEY);

  const $ = (id) => document.getElementById(id);
  let state = null;
  let busy = false;

  function fmt(v, digits) {
    return v === null || v === undefined ? "–" : Number(v).toFixed(digits);
  }

  function el(tag, text, cls) {
    const e = document.createElement(tag);
    if (text !== undefined && text !== null) e.textContent = String(text);
    if (cls) e.className = cls;
    return e;
  }

  function pfailText(p) {
    if (!p) return "–";
    return `${p.failures}/${p.samples} (${fmt(p.wilson95[0], 2)}–${fmt(p.wilson95[1], 2)})`;
  }

  function say(text, kind) {
    const m = $("message");
    m.textContent = text || "";
    m.className = "message " + (kind || "");
    m.hidden = !text;
  }

  function setBusy(on) {
    busy = on;
    for (const id of ["btn-success", "btn-failed", "btn-undo"]) $(id).disabled = on;
    if (!on && state) $("btn-undo").disabled = state.records === 0;
  }

  function renderNext(s) {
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

  function renderPlan(s) {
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
        c.p_failure ? pfailText(c.p_failure) : "", c.status,
        c.f_measured_n === null ? "" : fmt(c.f_measured_n, 2), c.record_note || c.note || "",
      ];
      cells.forEach((v, i) => {
        const td = el("td", v);
        if (i === 3) td.className = "zone-" + c.zone;
        if (i === 6) td.className = "status status-" + String(c.outcome).replace(/_.*/, "");
        tr.append(td);
      });
      body.append(tr);
    }
  }

  function render(s) {
    state = s;
    $("platform").textContent = `— ${s.platform}`;
    const st = $("campaign-status");
    st.textContent = s.stopped ? "stopped" : s.finished ? "finished" : `running · ${s.records} recorded`;
    st.className = "pill " + (s.stopped ? "pill-stopped" : s.finished ? "pill-done" : "pill-run");
    $("zones").textContent = `Zones: ${s.zones}. Set-points: model = ${s.settings.model}, ` +
      `rotors = ${s.settings.rotors}, eta = ${s.settings.eta}.`;
    $("pfail-model").textContent = s.p_failure_model
      ? `P(failure) is simulated, not measured: ${s.p_failure_model}.` : "";
    renderNext(s);
    renderPlan(s);
    setBusy(false);
  }

  async function call(method, url, body) {
    const headers = { Accept: "application/json" };
    if (body !== undefined) headers["Content-Type"] = "application/json";
    if (token) headers["X-Pushsafe-Token"] = token;
    const r = await fetch(url, {
      method, headers, body: body === undefined ? undefined : JSON.stringify(body),
      cache: "no-store", credentials: "same-origin",
    });
    let doc = null;
    try { doc = await r.json(); } catch (e) { doc = { error: `HTTP ${r.status}` }; }
    return { status: r.status, doc };
  }

  async function refresh() {
    if (busy) return;
    try {
      const { status, doc } = await call("GET", "/api/state");
      if (status === 200) render(doc);
      else say(doc.error || `HTTP ${status}`, "error");
    } catch (e) {
      say("The console server does not answer; records shown may be old.", "error");
    }
  }

  async function recordOutcome(outcome) {
    if (busy || !state || !state.next) return;
    const n = state.next;
    const label = `β₀ = ${n.beta_deg}°, φ₀ = ${n.phi_deg}°`;
    if (outcome === "failed" &&
        !window.confirm(`Record FAILED for ${label}? By the stop rule no riskier case is flown.`)) {
      return;
    }
    const body = { beta_deg: n.beta_deg, phi_deg: n.phi_deg, outcome };
    const f = $("force").value.trim();
    if (f !== "") {
      const v = Number(f);
      if (!Number.isFinite(v) || v < 0) { say("Measured force: a number of newtons, ≥ 0.", "error"); return; }
      body.f_measured_n = v;
    }
    const note = $("note").value.replace(/[\r\n\t]+/g, " ").trim();
    if (note) body.note = note;
    setBusy(true);
    try {
      const { status, doc } = await call("POST", "/api/outcomes", body);
      if (status === 201) {
        $("force").value = "";
        $("note").value = "";
        render(doc);
        say(`Recorded ${outcome} for ${label}.`, "ok");
      } else {
        setBusy(false);
        say(doc.error || `HTTP ${status}`, "error");
        refresh();
      }
    } catch (e) {
      setBusy(false);
      say("Not recorded: the console server does not answer. Try again.", "error");
    }
  }

  async function undo() {
    if (busy || !state || !state.last) return;
    const l = state.last;
    if (!window.confirm(`Undo the last record: ${l.outcome} for β₀ = ${l.beta_deg}°, φ₀ = ${l.phi_deg}°?`)) return;
    setBusy(true);
    try {
      const { status, doc } = await call("DELETE", "/api/outcomes/last");
      if (status === 200) { render(doc); say("Last record undone (it stays in the file's history).", "ok"); }
      else { setBusy(false); say(doc.error || `HTTP ${status}`, "error"); }
    } catch (e) {
      setBusy(false);
      say("Not undone: the console server does not answer.", "error");
    }
  }

  $("btn-success").addEventListener("click", () => recordOutcome("success"));
  $("btn-failed").addEventListener("click", () => recordOutcome("failed"));
  $("btn-undo").addEventListener("click", undo);
  $("record").addEventListener("submit", (e) => e.preventDefault());
  refresh();
  setInterval(refresh, 10000);
})();
