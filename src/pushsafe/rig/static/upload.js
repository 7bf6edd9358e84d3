// pushsafe rig console, the "Logs and learning" section: upload a flown case's log files
// (POST /api/logs, JSON with the files in base64), then show what the console learned from
// them: the ceiling with its 95 % interval, and for every case the predicted largest rotor
// command (made before the case flew) against the measured one, and P(saturation).
// A section of app.js's list (see its head comment); loaded after app.js (defer).
//
// The upload is answered once its files are read and kept; the learning from them runs in
// the server's background, and the page says "Learning from N flown case(s)…" until the
// update arrives (app.js reads the state again meanwhile).
//
// "Flown case" is set to the case just recorded whenever a new record appears (its logs are
// the ones that come next); otherwise it keeps the person's choice. The server refuses logs
// that are evidently another case's, and the page says which case each upload went to and
// which of a case's uploads is used (the latest).
"use strict";

(function (rig) {
  const $ = (id) => document.getElementById(id);
  const { el, fmt } = rig;
  let newestSeen = 0;  // the largest record id drawn so far: a larger one is a new record

  function readBase64(file) {
    return new Promise((resolve, reject) => {
      const r = new FileReader();
      r.onload = () => resolve(String(r.result).replace(/^data:[^,]*,/, ""));
      r.onerror = () => reject(r.error);
      r.readAsDataURL(file);
    });
  }

  function caseKey(c) { return `${c.beta_deg},${c.phi_deg}`; }

  function commandText(v, lo, hi) {
    if (v === null || v === undefined) return "";
    return lo === null || lo === undefined ? fmt(v, 3) : `${fmt(v, 3)} [${fmt(lo, 3)}, ${fmt(hi, 3)}]`;
  }

  function pText(p) {
    if (p === null || p === undefined) return "";
    return p < 0.001 ? "< 0.001" : p > 0.999 ? "> 0.999" : fmt(p, 3);
  }

  function caseText(c) { return `β₀ = ${c.beta_deg}°, φ₀ = ${c.phi_deg}°`; }

  // "upload 2 of 2 used (the latest)": which of a flown case's uploads the learning reads
  function usedText(p) {
    if (!p.uploads) return "";
    return `upload ${p.upload_used} of ${p.uploads} used${p.uploads > 1 ? " (the latest)" : ""}`;
  }

  function render(s) {
    const L = s.learning;
    // the flown cases, latest first: the one the files belong to
    const sel = $("log-case");
    const flown = s.predictions.filter((p) => p.flown).reverse();
    const had = sel.value;
    sel.replaceChildren();
    for (const p of flown) {
      const o = el("option", `${caseText(p)} (${p.outcome}` +
        `${p.uploads ? `, logs: ${usedText(p)}` : ""})`);
      o.value = caseKey(p);
      sel.append(o);
    }
    const last = s.last ? s.last.id : 0;
    if (flown.length && last > newestSeen) sel.value = caseKey(flown[0]);  // just recorded
    else if (had && flown.some((p) => caseKey(p) === had)) sel.value = had;
    newestSeen = Math.max(newestSeen, last);
    $("upload-form").hidden = flown.length === 0;
    $("upload-none").hidden = flown.length > 0;
    // every flown case's kept logs, and which upload is used
    const kept = $("logs-kept");
    kept.replaceChildren();
    for (const p of flown.filter((q) => q.uploads)) {
      const li = el("li", `${caseText(p)}: ${p.logs.join(", ")} — ${usedText(p)}`);
      li.dataset.beta = p.beta_deg;
      li.dataset.phi = p.phi_deg;
      kept.append(li);
    }
    kept.hidden = !kept.children.length;

    // while the server learns (in the background), say so; the page reads the state again
    const before = s.learned
      ? ` Shown until it is done: what was learned from ${s.learned.flights} flown case(s) before.` : "";
    $("learn-status").textContent = !L.on ? L.why
      : L.running ? `Learning from ${L.learning_from} flown case(s)…${before}`
      : (L.why || `Learned from ${s.learned.flights} flown case(s) in ${fmt(s.learned.seconds, 1)} s. ` +
         `A case whose P(failure) exceeds ${L.max_risk} is not run.`);
    $("learn-status").classList.toggle("notice", !!L.running);
    const dl = $("learned");
    dl.replaceChildren();
    if (s.learned) {
      const q = s.learned;
      const rows = [
        ["Thrust ceiling per rotor", `${fmt(q.max_per_rotor.mean, 2)} N`,
          `95 %: ${fmt(q.max_per_rotor.low, 2)}–${fmt(q.max_per_rotor.high, 2)} N`],
        ["Thrust curve k", fmt(q.thrust_curve.mean, 2),
          `95 %: ${fmt(q.thrust_curve.low, 2)}–${fmt(q.thrust_curve.high, 2)}`],
        ["CoM offset", `${fmt(1000 * q.com_offset_y.mean, 1)} mm`,
          `95 %: ${fmt(1000 * q.com_offset_y.low, 1)}–${fmt(1000 * q.com_offset_y.high, 1)} mm`],
      ];
      for (const [k, v, ci] of rows) {
        const d = el("div", null, "sp");
        const dd = el("dd", v);
        dd.append(el("span", ci, "ci"));
        d.append(el("dt", k), dd);
        dl.append(d);
      }
    }
    const fit = $("learn-fit");
    const F = s.learned && s.learned.fit;
    fit.hidden = !F;
    if (F) {
      fit.textContent = F.text;
      fit.classList.toggle("error", !F.ok);
    }
    $("learn-model").textContent = L.on && L.method
      ? `Predicted, not measured: ${L.method}; ${L.headroom}.` +
        (L.notes.length ? ` ${L.notes.join(" ")}` : "")
      : "";

    const body = $("predictions").tBodies[0];
    const labels = Array.from($("predictions").tHead.rows[0].cells, (th) => th.dataset.short ?? th.textContent);
    body.replaceChildren();
    $("predictions-wrap").hidden = !L.on;
    if (!L.on) return;
    for (const p of s.predictions) {
      const tr = el("tr");
      tr.dataset.beta = p.beta_deg;
      tr.dataset.phi = p.phi_deg;
      tr.dataset.flown = p.flown;
      const notes = p.flown ? (p.log_notes || []).join("; ") : (p.note || "");
      const cells = [
        p.beta_deg, p.phi_deg, p.flown ? p.outcome : p.status,
        commandText(p.predicted_max_command, p.predicted_max_command_low, p.predicted_max_command_high),
        p.flown ? (p.measured_max_command === null ? (p.logs.length ? "no window" : "no logs")
          : fmt(p.measured_max_command, 3)) : "",
        pText(p.p_saturation), notes,
      ];
      cells.forEach((v, i) => {
        const td = el("td", v, "p-" + i);
        td.dataset.label = labels[i];
        if (i === 2) td.classList.add("status", "status-" + String(v).replace(/ .*/, ""));
        tr.append(td);
      });
      body.append(tr);
    }
  }

  function setBusy(on) {
    $("btn-upload").disabled = on;
  }

  async function upload(e) {
    e.preventDefault();
    const s = rig.state;
    if (rig.busy || !s) return;
    const files = Array.from($("log-files").files || []);
    if (!files.length) { rig.say("Choose the case's log files first.", "error"); return; }
    const total = files.reduce((n, f) => n + f.size, 0);
    const most = Math.floor((s.learning.upload_max_bytes * 3) / 4);
    if (total > most) {
      rig.say(`The files hold ${(total / 1048576).toFixed(1)} MiB; at most ` +
        `${(most / 1048576).toFixed(0)} MiB per upload.`, "error");
      return;
    }
    const [beta, phi] = $("log-case").value.split(",").map(Number);
    rig.setBusy(true);
    rig.say("Uploading…");
    try {
      const sent = [];
      for (const f of files) sent.push({ name: f.name, data: await readBase64(f) });
      const { status, doc } = await rig.call("POST", "/api/logs",
        { beta_deg: beta, phi_deg: phi, files: sent });
      rig.setBusy(false);
      if (status === 201) {
        $("log-files").value = "";
        const u = doc.upload;  // where the server put them
        const which = u.uploads_of_case > 1
          ? `upload ${u.of_case} of ${u.uploads_of_case} for this case: ` +
            (u.used ? "the latest, the one used" : "a later one is used")
          : "its first upload";
        rig.say(`Kept ${u.files.length} log file(s) for ${caseText(u)} (${which})` +
          (doc.learning.running ? "; learning from them…" : "."), "ok");
        rig.render(doc);
      } else {
        rig.say(doc.error || `HTTP ${status}`, "error");
      }
    } catch (err) {
      rig.setBusy(false);
      rig.say("Not kept: the console server does not answer, or a file cannot be read.", "error");
    }
  }

  document.addEventListener("DOMContentLoaded", () => {
    $("upload-form").addEventListener("submit", upload);
  });
  rig.addSection({ render, setBusy });
})(window.pushsafeRig);
