/* node_run.js: the console's module and simulation core under node, for the equivalence
 * checks (tests/test_console_wasm.py). It loads a built console folder's model.js,
 * sct_module.js and sim.js exactly as the page does (classic scripts, one global scope).
 *
 *   node node_run.js DIR eval K N_IN N_OUT IN.bin OUT.bin
 *       rows of N_IN float64 (little-endian) -> per row N_OUT outputs and the status of
 *       function K (SCT.Sim.callIndex: sct_d_call through the page's scratch area), as float64
 *   node node_run.js DIR batch K N_IN N_OUT IN.bin OUT.bin
 *       the same through the batch entry (sct_console_batch: sct_d_call_batch on as many rows
 *       at a time as the module's batch area holds)
 *   node node_run.js DIR replay RUN STEPS
 *       SCT.replay of SCT_MODEL.runs[RUN] (the page's replay), STEPS steps; prints JSON
 *       {t: [...], x: [[quat, phi], ...], states: [...]} (x[0] the start)
 *   node node_run.js DIR drive LAW STEPS PHI0 S1 .. S6 ELL
 *       the page's loop holding the command S, l with the model's limits, from PHI0 (comma-
 *       separated), until STEPS steps or a stop; prints JSON {x, phidot, states}
 */
"use strict";
const fs = require("fs");
const path = require("path");
const vm = require("vm");

const [dir, mode, ...rest] = process.argv.slice(2);
for (const name of ["model.js", "sct_module.js", "sim.js"]) {
  vm.runInThisContext(fs.readFileSync(path.join(dir, name), "utf8"), { filename: name });
}
const model = vm.runInThisContext("SCT_MODEL");
const wasm = vm.runInThisContext("SCT_WASM_BASE64");

(async () => {
  const mod = await SCT.instantiate(wasm);
  if (mode === "eval") {
    const [k, nIn, nOut] = rest.slice(0, 3).map(Number);
    const buf = fs.readFileSync(rest[3]);
    const rows = new Float64Array(buf.buffer, buf.byteOffset, buf.byteLength / 8);
    const count = rows.length / nIn;
    const result = new Float64Array(count * (nOut + 1));
    const sim = new SCT.Sim(mod, model);
    for (let r = 0; r < count; ++r) {
      const { status, out } = sim.callIndex(k, rows.subarray(r * nIn, (r + 1) * nIn));   // the page's own call
      if (out.length !== nOut) {
        throw new Error(`function ${k} has ${out.length} outputs, expected ${nOut}`);
      }
      result.set(out, r * (nOut + 1));
      result[r * (nOut + 1) + nOut] = status;
    }
    fs.writeFileSync(rest[4], Buffer.from(result.buffer));
  } else if (mode === "batch") {
    const [k, nIn, nOut] = rest.slice(0, 3).map(Number);
    const buf = fs.readFileSync(rest[3]);
    const rows = new Float64Array(buf.buffer, buf.byteOffset, buf.byteLength / 8);
    const count = rows.length / nIn;
    const result = new Float64Array(count * (nOut + 1));
    const per = mod.sct_console_batch_rows(k);
    for (let r0 = 0; r0 < count; r0 += per) {
      const m = Math.min(per, count - r0);
      const area = new Float64Array(mod.memory.buffer, mod.sct_console_batch_area(), m * Math.max(nIn, nOut + 1));
      area.set(rows.subarray(r0 * nIn, (r0 + m) * nIn));
      const st = mod.sct_console_batch(k, m);
      if (st !== 0) {
        throw new Error(`function ${k}: sct_console_batch answered ${st}`);
      }
      result.set(new Float64Array(mod.memory.buffer, mod.sct_console_batch_area(), m * (nOut + 1)), r0 * (nOut + 1));
    }
    fs.writeFileSync(rest[4], Buffer.from(result.buffer));
  } else if (mode === "replay") {
    const run = model.runs.find((r) => r.name === rest[0]);
    if (run === undefined) {
      throw new Error(`no run ${rest[0]} in model.js`);
    }
    const sim = new SCT.Sim(mod, model);
    SCT.replay(sim, run);
    const t = [sim.t], x = [sim.stateVector()], states = [];
    for (let i = 0; i < Number(rest[1]); ++i) {
      states.push(sim.step().stateName);
      t.push(sim.t);
      x.push(sim.stateVector());
    }
    process.stdout.write(JSON.stringify({ t, x, states }));
  } else if (mode === "drive") {
    // the page's loop under a held command, limits on: STEPS steps from PHI0 (comma-separated)
    const [law, steps, phi0, ...cmd] = rest;
    const v = cmd.map(Number);
    const sim = new SCT.Sim(mod, model);
    sim.reset(phi0.split(",").map(Number));
    sim.setCommand({ S: v.slice(0, 6), ell: v[6], law, param: model.law_param[law], limits: true });
    const x = [sim.stateVector()], phidot = [], states = [];
    for (let i = 0; i < Number(steps); ++i) {
      const r = sim.step();
      states.push(r.stateName);
      x.push(sim.stateVector());
      phidot.push(sim.phidot);
      if (sim.stopped) {
        break;
      }
    }
    process.stdout.write(JSON.stringify({ x, phidot, states }));
  } else {
    throw new Error(`unknown mode ${mode} (eval, batch, replay or drive)`);
  }
})().catch((e) => {
  process.stderr.write(`node_run: ${e.message}\n`);
  process.exit(1);
});
