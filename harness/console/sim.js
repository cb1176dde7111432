/* sim.js: the operator console's simulation core, over the WebAssembly module
 * (sct_console.c: the generated double C and the operator loop's step, harness/c/sct_loop.c).
 *
 * A classic script (the page works from file://, where modules and fetch are refused); it
 * defines the global SCT, and module.exports under node, where the equivalence tests run it.
 *
 * The state is the zero-momentum free-flyer's: base attitude quat [w, x, y, z] (base ->
 * inertial) and joint angles phi. Every step is one sct_loop_step (RK4 at the fixed step dt,
 * the law evaluated by the module). The base position is not integrated: the system
 * centroid is fixed, r_0 = r_g - r_0g(quat, phi) with r_g = r_0g at reset, so r_0 = 0 at
 * reset (symbolic/MATH.md section 6).
 */
(function (root) {
  "use strict";

  function decodeBase64(text) {
    if (typeof Buffer !== "undefined") {
      return new Uint8Array(Buffer.from(text, "base64"));
    }
    const bin = atob(text);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; ++i) {
      bytes[i] = bin.charCodeAt(i);
    }
    return bytes;
  }

  /* The module from its base64 text (SCT_WASM_BASE64 of sct_module.js). */
  async function instantiate(base64) {
    const { instance } = await WebAssembly.instantiate(decodeBase64(base64), {});
    return instance.exports;
  }

  function cString(mod, ptr) {
    const bytes = new Uint8Array(mod.memory.buffer);
    let end = ptr;
    while (bytes[end] !== 0) {
      ++end;
    }
    return new TextDecoder().decode(bytes.subarray(ptr, end));
  }

  /* The scratch area's layout [doubles]: a step's command (9 values) at 0 and the state
   * (4 + n) at STEP_STATE, its results after the state; a function call's inputs at 0 and
   * its outputs at CALL_OUT. */
  const STEP_STATE = 16;
  const CALL_OUT = 512;
  /* the step states after which the sim holds still until reset, as teleop_loop ends its run */
  const STOPS = ["STALLED", "JOINT_LIMIT", "SAFE_STOP"];

  class Sim {
    constructor(mod, model) {
      this.mod = mod;
      this.model = model;
      this.n = mod.sct_console_n();
      if (this.n !== model.n) {
        throw new Error(`module has ${this.n} joints, model.js ${model.n}`);
      }
      this.functions = {};
      for (let k = 0; k < mod.sct_console_n_functions(); ++k) {
        this.functions[cString(mod, mod.sct_console_function_name(k))] = k;
      }
      this.stateNames = Array.from({ length: mod.sct_console_n_states() },
                                   (_, s) => cString(mod, mod.sct_console_state_name(s)));
      this.stepOut = STEP_STATE + 4 + this.n;
      if (this.stepOut + this.n + 6 > mod.sct_console_scratch_size() || this.stepOut + this.n + 6 > CALL_OUT) {
        throw new Error(`n = ${this.n}: the step does not fit the module's scratch area`);
      }
      const lim = this.view(mod.sct_console_limits(), 3 * this.n);
      this.limits = {
        phidot_max: Array.from(lim.subarray(0, this.n)),
        phi_min: Array.from(lim.subarray(this.n, 2 * this.n)),
        phi_max: Array.from(lim.subarray(2 * this.n, 3 * this.n)),
      };
      this.dt = model.dt;
      this.command = { S: [0, 0, 0, 0, 0, 0], ell: 0, law: model.laws[0], param: 0, limits: true };
      this.reset(model.starts[Object.keys(model.starts)[0]]);
    }

    /* n doubles at byte address ptr, or the scratch area from double offset off. */
    view(ptr, count) {
      return new Float64Array(this.mod.memory.buffer, ptr, count);
    }

    scratch(off, count) {
      return new Float64Array(this.mod.memory.buffer, this.mod.sct_console_scratch() + 8 * off, count);
    }

    statusName(st) {
      return cString(this.mod, this.mod.sct_status_string(st));
    }

    limitsOf() {
      return this.limits;
    }

    /* Evaluate function k of the generated table on its concatenated inputs: the status and
     * the outputs, concatenated. */
    callIndex(k, inputs) {
      const nOut = this.mod.sct_console_out_total(k);
      if (nOut < 0 || CALL_OUT + nOut > this.mod.sct_console_scratch_size() || inputs.length > CALL_OUT) {
        throw new Error(`function ${k}: ${inputs.length} inputs, ${nOut} outputs do not fit the scratch area`);
      }
      this.scratch(0, inputs.length).set(inputs);
      const base = this.mod.sct_console_scratch();
      const st = this.mod.sct_d_call(k, base, base + 8 * CALL_OUT);
      return { status: st, out: Array.from(this.scratch(CALL_OUT, nOut)) };
    }

    call(name, inputs) {
      const k = this.functions[name];
      if (k === undefined) {
        throw new Error(`no function ${name} in the module`);
      }
      return this.callIndex(k, inputs);
    }

    stateVector() {
      return this.quat.concat(this.phi);
    }

    /* Start a run at phi0 (base attitude identity, t = 0). */
    reset(phi0) {
      this.steps = 0;
      this.t = 0;
      this.quat = [1, 0, 0, 0];
      this.phi = Array.from(phi0);
      this.phidot = new Array(this.n).fill(0);
      this.w0 = [0, 0, 0];
      this.last = { state: 0, stateName: this.stateNames[0], lawStatus: 0, lawStatusName: this.statusName(0) };
      this.stopped = false;
      const k = this.kinematics();
      this.r_g = k.r_0g;
      this.detA0 = this.closedForms().detA;
      this.line = null;
      this.startLine();
    }

    /* Hold a new command: S (normalized here; zero holds still), ell, law name, param, limits. */
    setCommand(cmd) {
      const S = Array.from(cmd.S);
      const norm = Math.hypot(...S);
      const unit = norm > 0 ? S.map((v) => v / norm) : [0, 0, 0, 0, 0, 0];
      const prev = this.command.S;
      this.command = {
        S: unit,
        ell: cmd.ell,
        law: cmd.law,
        param: cmd.param,
        limits: cmd.limits !== false,
      };
      if (unit.some((v, i) => v !== prev[i])) {
        this.startLine();
      }
    }

    /* The commanded line: through the end effector where the command direction began, along S_v. */
    startLine() {
      const p = this.diag(true).p_e;
      this.line = { origin: p, dir: this.command.S.slice(0, 3) };
    }

    /* One control period: {state, stateName, lawStatus, lawStatusName, joint}. After a stop
     * (STALLED, JOINT_LIMIT, SAFE_STOP) the sim holds still, joint rates zero, until reset. */
    step() {
      const n = this.n;
      if (this.stopped) {
        return this.last;
      }
      const law = this.functions[this.command.law];
      const c = this.command;
      const cmd = this.scratch(0, 9);
      cmd.set([...c.S, c.ell, c.param, this.dt]);
      this.scratch(STEP_STATE, 4 + n).set(this.stateVector());
      const base = this.mod.sct_console_scratch();
      const st = this.mod.sct_console_step(law === undefined ? -1 : law, c.limits ? 1 : 0, base,
                                           base + 8 * STEP_STATE, base + 8 * this.stepOut);
      const s = Array.from(this.scratch(STEP_STATE, 4 + n));
      const out = Array.from(this.scratch(this.stepOut, n + 6));
      this.phidot = out.slice(0, n);
      this.w0 = out.slice(n, n + 3);
      this.scale = out[n + 3];
      if (this.stateNames[st] === "OK" || this.stateNames[st] === "RATE_LIMITED") {
        this.quat = s.slice(0, 4);
        this.phi = s.slice(4);
        this.steps += 1;
        this.t = this.steps * this.dt;
      }
      const lawStatus = out[n + 4];
      this.last = {
        state: st,
        stateName: this.stateNames[st],
        lawStatus,
        lawStatusName: this.statusName(lawStatus),
        joint: out[n + 5],
      };
      this.stopped = STOPS.includes(this.last.stateName);
      return this.last;
    }

    kinematics() {
      const r = this.call("kinematics", this.stateVector());
      return { p_e: r.out.slice(0, 3), R_e: r.out.slice(3, 12), r_0g: r.out.slice(12, 15) };
    }

    closedForms() {
      const r = this.call("closed_forms", this.stateVector());     // det_A, adj_A[, n_cof, c, cTc]
      return { detA: r.out[0], cTc: this.model.has_nullspace ? r.out[r.out.length - 1] : null };
    }

    /* Diagnostics of the current state (what the gauges and the 3D view show). */
    diag(pointsOnly) {
      const n = this.n;
      const k = this.kinematics();
      const r_0 = [0, 1, 2].map((i) => this.r_g[i] - k.r_0g[i]);
      const p_e = [0, 1, 2].map((i) => r_0[i] + k.p_e[i]);
      if (pointsOnly) {
        return { p_e };
      }
      const pj = this.call("joint_positions", this.stateVector()).out;
      const joints = [];
      for (let j = 0; j < n; ++j) {
        joints.push([0, 1, 2].map((i) => r_0[i] + pj[i * n + j]));
      }
      const [w, x, y, z] = this.quat;
      const R_0 = [
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
      ];
      const cf = this.closedForms();
      const d = [0, 1, 2].map((i) => p_e[i] - this.line.origin[i]);
      const u = this.line.dir;
      const un = Math.hypot(...u);
      let offLine = Math.hypot(...d);
      let along = 0;
      if (un > 0) {
        along = (d[0] * u[0] + d[1] * u[1] + d[2] * u[2]) / un;
        offLine = Math.hypot(...d.map((di, i) => di - (along * u[i]) / un));   // |d - (d.u) u|: no cancellation floor
      }
      return {
        p_e,
        r_0,
        R_0,
        joints,
        detA: cf.detA,
        detARel: this.detA0 !== 0 ? cf.detA / this.detA0 : null,
        cTc: cf.cTc,
        phidotNorm: Math.hypot(...this.phidot),
        baseAngle: 2 * Math.atan2(Math.hypot(x, y, z), Math.abs(w)),
        offLine,
        travel: along,
        finite: [cf.detA, cf.cTc, ...p_e].every((v) => v === null || Number.isFinite(v)),
      };
    }
  }

  /* Set sim up for one of SCT_MODEL.runs (the paper's runs): its start, law, S, l, param and
   * step, limits off (the paper's runs have none). */
  function replay(sim, run) {
    sim.dt = run.dt;
    sim.setCommand({ S: run.S, ell: run.ell, law: run.law, param: run.param, limits: false });
    sim.reset(run.phi0);
  }

  const SCT = { instantiate, Sim, replay };
  root.SCT = SCT;
  if (typeof module !== "undefined" && module.exports) {
    module.exports = SCT;
  }
})(typeof globalThis !== "undefined" ? globalThis : this);
