/* console.js: the operator console. Reads the operator's input (keyboard, gamepad or 3D
 * mouse, on-screen buttons) into the command screw S, steps the simulation (SCT.Sim: the
 * generated law in WebAssembly) at the fixed period SCT_MODEL.dt in real time, and shows
 * the robot (render.js), the live gauges and the strip charts.
 *
 * window.sctConsole: read-only hooks for tests (state(), errors).
 */
"use strict";

(function () {
  var M = SCT_MODEL;

  // --- operator input --------------------------------------------------------------------
  /* S = [v; w] (inertial frame): key -> [component, sign]; the first key of a pair is + */
  var KEYMAP = {
    w: [0, 1], s: [0, -1], a: [1, 1], d: [1, -1], q: [2, 1], e: [2, -1],
    i: [3, 1], k: [3, -1], j: [4, 1], l: [4, -1], u: [5, 1], o: [5, -1],
  };
  var AXIS_NAMES = ["vx", "vy", "vz", "wx", "wy", "wz"];
  var AXIS_KEYS = [["W", "S"], ["A", "D"], ["Q", "E"], ["I", "K"], ["J", "L"], ["U", "O"]];
  var GAMEPAD_DEADZONE = 0.12;
  /* the strip charts show the last PLOT_WALL seconds of wall-clock time (times the time warp
   * in simulated time), PLOT_SAMPLES samples over the window */
  var PLOT_WALL = 20, PLOT_SAMPLES = 1000;
  /* wall-clock budget of the steps of one animation frame [ms]: past it, the rest of the
   * frame's simulated time is dropped (the simulation runs slower than real time) */
  var FRAME_BUDGET_MS = 25, MAX_FRAME_S = 0.1;

  var el = function (id) { return document.getElementById(id); };
  var errors = [];

  function showError(msg) {
    errors.push(String(msg));
    var box = el("error");
    if (!box) {
      box = document.createElement("div");
      box.id = "error";
      document.body.insertBefore(box, document.body.firstChild.nextSibling);
    }
    box.textContent = errors.join("\n");
  }
  window.addEventListener("error", function (e) { showError(e.message || e); });
  window.addEventListener("unhandledrejection", function (e) { showError(e.reason && e.reason.message || e.reason); });

  // --- formatting: every number shown is finite, or "—" with the reason --------------------
  function fmt(v, digits, unit) {
    if (v === null || v === undefined) return null;
    if (!isFinite(v)) return null;
    var a = Math.abs(v), s;
    if (a !== 0 && (a < 1e-3 || a >= 1e5)) s = v.toExponential(digits - 1);
    else s = v.toPrecision(digits);
    return s + (unit ? " " + unit : "");
  }

  function isSC(law) { return (M.sc_laws || []).indexOf(law) >= 0; }

  /* the console's starting l per law: the paper run's l for that law where there is one,
   * else the l of the model's SC runs for an SC law, else 1 (SC) or 0.1 m/s (other laws) */
  function defaultEll(law) {
    var runs = M.runs || [];
    for (var i = 0; i < runs.length; i++) if (runs[i].law === law) return runs[i].ell;
    for (i = 0; i < runs.length; i++) if (isSC(runs[i].law) && isSC(law)) return runs[i].ell;
    return isSC(law) ? 1 : 0.1;
  }

  // --- strip charts -----------------------------------------------------------------------
  function Strip(parent, title, opts) {
    this.opts = opts || {};
    var box = document.createElement("div");
    box.className = "plot";
    var head = document.createElement("div");
    head.className = "plot-title";
    this.titleEl = document.createElement("span");
    this.titleEl.textContent = title;
    this.valueEl = document.createElement("span");
    head.appendChild(this.titleEl);
    head.appendChild(this.valueEl);
    this.canvas = document.createElement("canvas");
    box.appendChild(head);
    box.appendChild(this.canvas);
    parent.appendChild(box);
    this.t = [];
    this.v = [];
  }
  Strip.prototype.clear = function () { this.t = []; this.v = []; };
  Strip.prototype.push = function (t, v) {
    this.t.push(t);
    this.v.push(v === null || v === undefined ? NaN : v);
    if (this.t.length > 2 * PLOT_SAMPLES) { this.t = this.t.slice(-PLOT_SAMPLES); this.v = this.v.slice(-PLOT_SAMPLES); }
  };
  Strip.prototype.draw = function (tNow, window_) {
    var cv = this.canvas, dpr = window.devicePixelRatio || 1;
    var w = Math.max(1, Math.round(cv.clientWidth * dpr)), h = Math.max(1, Math.round(cv.clientHeight * dpr));
    if (cv.width !== w || cv.height !== h) { cv.width = w; cv.height = h; }
    // the window ends now; until it is full it starts at the first sample
    var g = cv.getContext("2d"), log = this.opts.log, t0 = Math.max(tNow - window_, this.t.length ? this.t[0] : tNow);
    var span = Math.max(tNow - t0, 1e-9);
    g.clearRect(0, 0, w, h);
    var ys = [], lo = Infinity, hi = -Infinity;
    for (var i = 0; i < this.t.length; i++) {
      var v = this.v[i], y = log ? (v > 0 ? Math.log10(v) : NaN) : v;
      ys.push(y);
      if (this.t[i] >= t0 && isFinite(y)) { lo = Math.min(lo, y); hi = Math.max(hi, y); }
    }
    var last = this.v.length ? this.v[this.v.length - 1] : NaN;
    var shown = fmt(last, 4, this.opts.unit);
    this.valueEl.textContent = shown || (this.t.length ? "— (" + (this.opts.none || "non-finite") + ")" : "—");
    g.font = (10 * dpr) + "px sans-serif";
    g.fillStyle = "#6b7280";
    if (!isFinite(lo)) {
      g.fillText(this.opts.none || (this.t.length ? (log ? "no positive samples (log scale)" : "no finite samples") :
        "no samples yet"), 4 * dpr, h / 2);
      return;
    }
    if (hi - lo < 1e-12 * Math.max(1, Math.abs(hi))) { hi += log ? 0.5 : Math.max(1e-9, Math.abs(hi) * 0.05); lo -= log ? 0.5 : Math.max(1e-9, Math.abs(lo) * 0.05); }
    var pad = 12 * dpr, X = function (t) { return (t - t0) / span * w; }, Y = function (y) { return h - pad - (y - lo) / (hi - lo) * (h - 2 * pad); };
    g.strokeStyle = "#e2e8f0";
    g.beginPath(); g.moveTo(0, Y(lo)); g.lineTo(w, Y(lo)); g.moveTo(0, Y(hi)); g.lineTo(w, Y(hi)); g.stroke();
    g.strokeStyle = this.opts.color || "#2b6cb0";
    g.lineWidth = 1.5 * dpr;
    g.beginPath();
    var pen = false;
    for (i = 0; i < ys.length; i++) {
      if (this.t[i] < t0 || !isFinite(ys[i])) { pen = false; continue; }
      if (pen) g.lineTo(X(this.t[i]), Y(ys[i])); else g.moveTo(X(this.t[i]), Y(ys[i]));
      pen = true;
    }
    g.stroke();
    var lab = function (y) { return log ? "1e" + y.toFixed(1) : fmt(y, 3); };
    g.fillText(lab(hi), 2 * dpr, pad - 2 * dpr);
    g.fillText(lab(lo), 2 * dpr, h - 2 * dpr);
  };

  // --- the console ------------------------------------------------------------------------
  var C = {
    sim: null, view: null, paused: false, keys: {}, buttons: [0, 0, 0, 0, 0, 0], pad: [0, 0, 0, 0, 0, 0],
    padName: null, ell: {}, param: {}, replay: null, dt: M.dt, warp: 1, acc: 0, lastFrame: null,
    result: null, diag: null, steps: 0, cmdKey: null, line: null, nextTrail: 0, nextPlot: 0,
    plots: {}, counts: {}, phidotPeak: 0,
  };

  function selectedLaw() { return el("law").value; }

  function commandS() {
    if (C.replay) return C.replay.S.slice();
    var S = [0, 0, 0, 0, 0, 0];
    Object.keys(C.keys).forEach(function (k) { if (C.keys[k]) { var m = KEYMAP[k]; S[m[0]] += m[1]; } });
    for (var i = 0; i < 6; i++) S[i] = Math.max(-1, Math.min(1, S[i] + C.buttons[i] + C.pad[i]));
    return S;
  }

  function readParam(law) {
    if (!M.param_name || !M.param_name[law]) return 0;
    var p = C.param[law];
    return isFinite(p) ? p : M.law_param[law];
  }

  /* push the command to the simulation when any part of it changed; a new direction of S
   * starts a new commanded line through the current end-effector position */
  function currentCommand() {
    var law = selectedLaw();
    return { S: commandS(), ell: C.ell[law], law: law, param: readParam(law), limits: el("limits").checked };
  }

  function applyCommand() {
    var cmd = currentCommand(), S = cmd.S, key = JSON.stringify(cmd);
    if (key === C.cmdKey) return;
    C.sim.setCommand(cmd);
    C.cmdKey = key;
    var n = Math.hypot(S[0], S[1], S[2], S[3], S[4], S[5]);
    if (n > 0) {
      var dir = S.map(function (x) { return x / n; }), p = C.sim.diag().p_e;
      var tn = Math.hypot(dir[0], dir[1], dir[2]);
      if (!C.line || JSON.stringify(C.line.dir) !== JSON.stringify(dir)) {
        C.line = { dir: dir };
        C.view.setLine(tn > 0 ? p : null, tn > 0 ? [dir[0] / tn, dir[1] / tn, dir[2] / tn] : null);
      }
    }
  }

  function unit3(S) {
    var n = Math.hypot(S[0], S[1], S[2]);
    return n > 0 ? [S[0] / n, S[1] / n, S[2] / n] : null;
  }

  function stepOnce() {
    var t0 = C.sim.t;
    C.result = C.sim.step();
    var pd = C.sim.phidot, q = 0;
    for (var i = 0; i < pd.length; i++) q += pd[i] * pd[i];
    if (q > C.phidotPeak * C.phidotPeak) C.phidotPeak = Math.sqrt(q);
    C.steps++;
    C.counts[C.result.stateName] = (C.counts[C.result.stateName] || 0) + 1;
    if (C.sim.t > t0) sample(false);
  }

  /* trail and plot samples, spaced in simulated time (so the time warp costs no extra) */
  function sample(force) {
    var t = C.sim.t, win = PLOT_WALL * C.warp;
    if (!force && t < C.nextTrail && t < C.nextPlot) return;
    var d = C.sim.diag();
    C.diag = d;
    if (force || t >= C.nextTrail) {
      C.view.addTrail(d.p_e);
      C.nextTrail = t + M.dt * C.warp - 1e-12;
    }
    if (force || t >= C.nextPlot) {
      C.plots.det.push(t, d.detARel);
      C.plots.ctc.push(t, d.cTc);
      // the largest |phidot| since the last sample: a peak between samples is not lost
      C.plots.phidot.push(t, Math.max(d.phidotNorm, C.phidotPeak));
      C.phidotPeak = 0;
      C.plots.angle.push(t, d.baseAngle * 180 / Math.PI);
      C.plots.line.push(t, d.offLine);
      C.nextPlot = t + win / PLOT_SAMPLES - 1e-12;
    }
  }

  function setDt(dt) {
    C.dt = dt;
    C.sim.dt = dt;
  }

  /* the camera on the arm, the grid under the arm and the base box */
  function fitView(d) {
    C.view.fit(d.joints.concat([d.p_e]), [d.r_0].concat(SCTRender.boxCorners(d.r_0, d.R_0, M.base_box)));
  }

  function reset() {
    var start = el("start").value;
    C.replay = null;
    setDt(M.dt);
    C.sim.reset(M.starts[start].slice());
    C.cmdKey = null;
    C.line = null;
    C.view.setLine(null, null);
    C.view.clearTrail();
    Object.keys(C.plots).forEach(function (k) { C.plots[k].clear(); });
    C.nextTrail = C.nextPlot = 0;
    C.phidotPeak = 0;
    C.result = null;
    C.counts = {};
    C.acc = 0;
    applyCommand();
    var d = C.sim.diag();
    C.diag = d;
    fitView(d);
    sample(true);
    el("run-text").textContent = "";
  }

  function replay() {
    var run = M.runs[Number(el("run").value)];
    if (!run) return;
    if (M.laws.indexOf(run.law) < 0) { showError("run " + run.name + ": law " + run.law + " is not in this model"); return; }
    reset();
    el("law").value = run.law;
    C.ell[run.law] = run.ell;
    if (M.param_name && M.param_name[run.law]) C.param[run.law] = run.param;
    el("limits").checked = false;
    syncLawFields();
    C.replay = run;
    SCT.replay(C.sim, run);
    C.dt = run.dt;
    // the fields now say what SCT.replay set: no second setCommand
    C.cmdKey = JSON.stringify(currentCommand());
    var n6 = Math.hypot.apply(null, run.S);
    C.line = { dir: run.S.map(function (x) { return x / n6; }) };
    C.view.setLine(C.sim.diag().p_e, unit3(run.S));
    C.view.clearTrail();
    var d = C.sim.diag();
    C.diag = d;
    fitView(d);
    sample(true);
    setPaused(false);
    el("run-text").textContent = "replaying " + run.name + " (dt = " + run.dt + " s, limits off); R ends it";
    el("run-text").title = run.title || "";
  }

  function setPaused(p) {
    C.paused = p;
    el("pause").textContent = p ? "run (Space)" : "pause (Space)";
    C.acc = 0;
  }

  function syncLawFields() {
    var law = selectedLaw(), pn = M.param_name && M.param_name[law];
    if (!(law in C.ell)) C.ell[law] = defaultEll(law);
    el("ell").value = Number(C.ell[law].toPrecision(6));
    el("ell-slider").value = Math.log10(Math.max(C.ell[law], 1e-3));
    el("param-row").style.display = pn ? "" : "none";
    if (pn) {
      if (!(law in C.param)) C.param[law] = M.law_param[law];
      el("param-label").textContent = pn;
      el("param").value = C.param[law];
    }
  }

  // --- gauges -----------------------------------------------------------------------------
  var GAUGES = [
    ["t", "t"], ["state", "step state"], ["law", "law status"], ["detARel", "det(A) / det(A) start"],
    ["detA", "det(A)"], ["cTc", "cᵀc"], ["phidot", "|φ̇| [rad/s]"], ["angle", "base rotation [deg]"],
    ["offLine", "distance from line [m]"], ["travel", "travel [m]"], ["rate", "steps/s"],
  ];
  function buildGauges() {
    var tb = el("gauges");
    GAUGES.forEach(function (g) {
      var tr = document.createElement("tr"), a = document.createElement("td"), b = document.createElement("td");
      a.textContent = g[1];
      b.id = "g-" + g[0];
      b.className = "value";
      tr.appendChild(a);
      tr.appendChild(b);
      tb.appendChild(tr);
    });
  }
  function gauge(id, text, reason) {
    var td = el("g-" + id);
    if (text === null) { td.textContent = "— (" + reason + ")"; td.className = "value na"; }
    else { td.textContent = text; td.className = "value"; }
  }

  var rateWindow = { t: 0, steps: 0, rate: null };
  function updateGauges(now) {
    var d = C.diag || C.sim.diag(), r = C.result;
    gauge("t", fmt(C.sim.t, 5, "s"), "non-finite");
    gauge("state", r ? r.stateName : "—", "");
    gauge("law", r ? r.lawStatusName + " (" + r.lawStatus + ")" : "—", "");
    if (!r) { gauge("state", null, "not stepped yet"); gauge("law", null, "not stepped yet"); }
    gauge("detARel", fmt(d.detARel, 5), isFinite(d.detA) ? "det(A) = 0 at start" : "non-finite");
    gauge("detA", fmt(d.detA, 5), "non-finite");
    gauge("cTc", fmt(d.cTc, 5), d.cTc === null ? "n = " + M.n + ": no null space" : "non-finite");
    gauge("phidot", fmt(d.phidotNorm, 5), "non-finite");
    gauge("angle", fmt(d.baseAngle * 180 / Math.PI, 5), "non-finite");
    gauge("offLine", fmt(d.offLine, 3), C.line ? "non-finite" : "no command yet");
    gauge("travel", fmt(d.travel, 5), "non-finite");
    if (now - rateWindow.t > 1000) {
      rateWindow.rate = rateWindow.t ? (C.steps - rateWindow.steps) / ((now - rateWindow.t) / 1000) : null;
      rateWindow.t = now;
      rateWindow.steps = C.steps;
    }
    gauge("rate", fmt(rateWindow.rate, 4), "measuring");

    var st = el("status"), banner = el("stop-banner"), name = r ? r.stateName : "READY";
    st.textContent = (C.paused ? "PAUSED · " : "") + name + (r ? " · law " + r.lawStatusName : "");
    var stopped = r && name !== "OK" && name !== "RATE_LIMITED";
    st.className = "status " + (stopped ? "status-stop" : name === "RATE_LIMITED" ? "status-rate" :
      C.paused ? "status-paused" : "status-ok");
    if (name === "SAFE_STOP") {
      banner.hidden = false;
      banner.textContent = "SAFE STOP — law status " + r.lawStatusName + ": joint rates zero. R resets.";
    } else if (name === "STALLED") {
      banner.hidden = false;
      banner.textContent = "STALLED — the law asks for far more than the rate limits (a non-SC law at a " +
        "singularity): joint rates zero. Release, command another direction, or reset.";
    } else if (name === "JOINT_LIMIT") {
      banner.hidden = false;
      banner.textContent = "JOINT LIMIT — joint " + (isFinite(r.joint) && r.joint >= 0 ? r.joint + 1 + " " : "") +
        "would leave its range: joint rates zero. Command away or reset.";
    } else if (stopped) {
      banner.hidden = false;
      banner.textContent = name + " — the step was not taken: joint rates zero.";
    } else banner.hidden = true;
  }

  // --- frame loop ---------------------------------------------------------------------------
  function pollGamepad() {
    var pads = [], pad = null;
    try {
      pads = navigator.getGamepads ? navigator.getGamepads() || [] : [];
    } catch (err) {
      pads = [];   // refused by the browser's permissions policy: no gamepad
    }
    for (var i = 0; i < pads.length; i++) if (pads[i] && pads[i].connected) { pad = pads[i]; break; }
    var S = [0, 0, 0, 0, 0, 0];
    if (pad) {
      var ax = function (k) { var v = pad.axes[k] || 0; return Math.abs(v) < GAMEPAD_DEADZONE ? 0 : v; };
      var bt = function (k) { var b = pad.buttons[k]; return b ? (typeof b === "object" ? b.value : b) : 0; };
      if (pad.mapping === "standard") {
        // left stick: x forward (up), y left; triggers: z; right stick: rotations about y and z; bumpers: about x
        S = [-ax(1), -ax(0), bt(7) - bt(6), bt(5) - bt(4), -ax(3), -ax(2)];
      } else {
        // 3D mouse (6 axes: translation x y z, rotation x y z)
        for (i = 0; i < 6 && i < pad.axes.length; i++) S[i] = ax(i);
      }
    }
    C.pad = S;
    var txt = pad ? "gamepad: " + pad.id.slice(0, 40) + (pad.mapping === "standard" ? " (standard mapping)" : " (6 axes)") : "gamepad: none";
    if (txt !== C.padName) { el("gamepad-text").textContent = txt; C.padName = txt; }
  }

  /* one animation frame; an exception stops the loop (and the simulation) with the error shown */
  function frame(now) {
    try {
      frameBody(now);
    } catch (err) {
      showError("the simulation stopped: " + (err && err.message || err));
      return;
    }
    requestAnimationFrame(frame);
  }

  function frameBody(now) {
    var elapsed = C.lastFrame === null ? 0 : Math.min((now - C.lastFrame) / 1000, MAX_FRAME_S);
    C.lastFrame = now;
    pollGamepad();
    applyCommand();
    if (!C.paused) {
      C.acc += elapsed * C.warp;
      var start = performance.now();
      while (C.acc >= C.dt) {
        stepOnce();
        C.acc -= C.dt;
        if (performance.now() - start > FRAME_BUDGET_MS) { C.acc = 0; break; }
      }
    }
    var d = C.sim.diag();
    C.diag = d;
    C.view.draw({ r_0: d.r_0, R_0: d.R_0, joints: d.joints, p_e: d.p_e, box: M.base_box });
    updateGauges(now);
    var win = PLOT_WALL * C.warp;
    Object.keys(C.plots).forEach(function (k) { C.plots[k].draw(C.sim.t, win); });
  }

  // --- controls -----------------------------------------------------------------------------
  function isTyping(e) {
    var t = e.target;
    return t && (t.tagName === "INPUT" && (t.type === "number" || t.type === "text"));
  }

  function buildControls() {
    el("model-name").textContent = M.name + " (n = " + M.n + ")";
    M.laws.forEach(function (law) {
      var o = document.createElement("option");
      o.value = law;
      o.textContent = law + (isSC(law) ? " (SC)" : "");
      el("law").appendChild(o);
    });
    // an SC law by default: it slows down at a singularity instead of stopping
    el("law").value = M.laws.indexOf("sc_pinv") >= 0 ? "sc_pinv" : (M.sc_laws && M.sc_laws[0]) || M.laws[0];
    Object.keys(M.starts).forEach(function (s) {
      var o = document.createElement("option");
      o.value = s;
      o.textContent = s;
      el("start").appendChild(o);
    });
    el("start").value = Object.keys(M.starts)[0];   // the default start is the first (model.js)
    (M.runs || []).forEach(function (run, i) {
      var o = document.createElement("option");
      o.value = String(i);
      var from = Object.keys(M.starts).filter(function (k) { return JSON.stringify(M.starts[k]) === JSON.stringify(run.phi0); });
      o.textContent = run.name + ": " + run.law + (from.length ? " from " + from[0] : "");
      o.title = run.title || "";
      el("run").appendChild(o);
    });
    if (!(M.runs || []).length) el("replay-set").hidden = true;
    var lim = C.sim.limitsOf(), parts = [];
    var finite = function (a) { return (a || []).filter(function (v) { return v !== null && isFinite(v); }); };
    var rates = finite(lim.phidot_max);
    if (rates.length) {
      var lo = Math.min.apply(null, rates), hi = Math.max.apply(null, rates);
      parts.push("|φ̇_k| ≤ " + fmt(lo, 3) + (hi > lo ? "…" + fmt(hi, 3) : "") + " rad/s");
    }
    if (finite(lim.phi_min).length || finite(lim.phi_max).length) parts.push("joint ranges");
    el("limits-text").textContent = parts.length ? parts.join(", ") : "(the model has none)";

    var grid = el("axis-buttons");
    [1, -1].forEach(function (sign) {
      AXIS_NAMES.forEach(function (name, i) {
        var b = document.createElement("button");
        b.type = "button";
        b.textContent = (sign > 0 ? "+" : "−") + name + " " + AXIS_KEYS[i][sign > 0 ? 0 : 1];
        b.id = "axis-" + (sign > 0 ? "p" : "m") + name;
        var on = function (e) { e.preventDefault(); C.buttons[i] = sign; b.classList.add("held"); };
        var off = function () { if (C.buttons[i] === sign) C.buttons[i] = 0; b.classList.remove("held"); };
        b.addEventListener("pointerdown", on);
        b.addEventListener("pointerup", off);
        b.addEventListener("pointerleave", off);
        b.addEventListener("pointercancel", off);
        grid.appendChild(b);
      });
    });

    el("law").addEventListener("change", function () { syncLawFields(); this.blur(); });
    el("ell").addEventListener("change", function () {
      var v = Number(this.value);
      if (isFinite(v) && v >= 0) { C.ell[selectedLaw()] = v; el("ell-slider").value = Math.log10(Math.max(v, 1e-3)); }
      else this.value = C.ell[selectedLaw()];
    });
    el("ell-slider").addEventListener("input", function () {
      var v = Number(Math.pow(10, Number(this.value)).toPrecision(3));
      C.ell[selectedLaw()] = v;
      el("ell").value = v;
    });
    el("ell-slider").addEventListener("change", function () { this.blur(); });
    el("param").addEventListener("change", function () {
      var v = Number(this.value);
      // the laws' ranges (generated/sc_teleop.h, SCT_E_PARAM): eps > 0 for sc_nullspace, lambda != 0 for dls
      var ok = isFinite(v) && (selectedLaw() === "dls" ? v !== 0 : v > 0);
      if (ok) C.param[selectedLaw()] = v; else this.value = C.param[selectedLaw()];
    });
    el("start").addEventListener("change", function () { reset(); this.blur(); });
    el("limits").addEventListener("change", function () { this.blur(); });
    el("warp").addEventListener("change", function () {
      C.warp = Number(this.value);
      Object.keys(C.plots).forEach(function (k) { C.plots[k].clear(); });
      C.nextTrail = C.nextPlot = 0;
      this.blur();
    });
    el("pause").addEventListener("click", function () { setPaused(!C.paused); this.blur(); });
    el("reset").addEventListener("click", function () { reset(); this.blur(); });
    el("step").addEventListener("click", function () { if (C.paused) { applyCommand(); stepOnce(); } this.blur(); });
    el("replay").addEventListener("click", function () { replay(); this.blur(); });

    window.addEventListener("keydown", function (e) {
      if (isTyping(e) || e.ctrlKey || e.metaKey || e.altKey) return;
      var k = (e.key || "").toLowerCase();
      if (k in KEYMAP) { C.keys[k] = true; e.preventDefault(); return; }
      if (e.repeat) return;
      if (k === " ") { e.preventDefault(); setPaused(!C.paused); }
      else if (k === "r") { e.preventDefault(); reset(); }
      else if (k === "n") { e.preventDefault(); if (C.paused) { applyCommand(); stepOnce(); } }
    });
    window.addEventListener("keyup", function (e) {
      var k = (e.key || "").toLowerCase();
      if (k in KEYMAP) C.keys[k] = false;
    });
    window.addEventListener("blur", function () { C.keys = {}; });

    var plots = el("plots");
    C.plots.det = new Strip(plots, "det(A)/det(A)₀ (log)", { log: true, color: "#c53030" });
    C.plots.ctc = new Strip(plots, "cᵀc (log)", { log: true, color: "#805ad5", none: M.n !== 7 ? "n = " + M.n + ": no null space" : null });
    C.plots.phidot = new Strip(plots, "|φ̇| [rad/s]", { unit: "rad/s", color: "#2b6cb0" });
    C.plots.angle = new Strip(plots, "base angle [deg]", { unit: "deg", color: "#2f855a" });
    C.plots.line = new Strip(plots, "off line [m] (log)", { log: true, unit: "m", color: "#b7791f" });
  }

  function trailLength() { return C.view.trailLen; }

  window.sctConsole = {
    ready: false,
    errors: errors,
    state: function () {
      var d = C.sim ? C.sim.diag() : null;
      return {
        t: C.sim ? C.sim.t : null, steps: C.steps, paused: C.paused, law: selectedLaw(),
        ell: C.ell[selectedLaw()], limits: el("limits").checked, replay: C.replay ? C.replay.name : null,
        stateName: C.result ? C.result.stateName : null, lawStatusName: C.result ? C.result.lawStatusName : null,
        phi: C.sim ? Array.prototype.slice.call(C.sim.phi) : null,
        phidot: C.sim ? Array.prototype.slice.call(C.sim.phidot) : null, S: C.sim ? commandS() : null,
        diag: d, trailLength: C.view ? trailLength() : 0, dt: C.dt, warp: C.warp,
        counts: JSON.parse(JSON.stringify(C.counts)),
      };
    },
  };

  function main() {
    buildGauges();
    SCT.instantiate(SCT_WASM_BASE64).then(function (module) {
      C.sim = new SCT.Sim(module, M);
      try {
        C.view = new SCTRender.View(el("view"));
      } catch (err) {
        showError(err.message);
        return;
      }
      buildControls();
      syncLawFields();
      reset();
      window.sctConsole.ready = true;
      requestAnimationFrame(frame);
    });
  }
  main();
})();
