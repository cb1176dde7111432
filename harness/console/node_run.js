/* node_run.js: the console's module and simulation core under node, for the equivalence
 * checks (tests/test_console_wasm.py). It loads a built console folder's model.js,
 * sct_module.js and sim.js exactly as the page does (classic scripts, one global scope).
 *
 *   node node_run.js DIR eval K N_IN N_OUT IN.bin OUT.bin
 *       rows of N_IN float64 (little-endian) -> per row N_OUT outputs and the status of
 *       sct_d_call(K, ...), as float64
 *   node node_run.js DIR replay RUN STEPS
 *       SCT.replay of SCT_MODEL.runs[RUN] (the page's replay), STEPS steps; prints JSON
 *       {t: [...], x: [[quat, phi], ...], states: [...]} (x[0] the start)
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
    const base = mod.sct_console_scratch();
    const inp = new Float64Array(mod.memory.buffer, base, nIn);
    const out = new Float64Array(mod.memory.buffer, base + 8 * 1024, nOut);
    for (let r = 0; r < count; ++r) {
      inp.set(rows.subarray(r * nIn, (r + 1) * nIn));
      const st = mod.sct_d_call(k, base, base + 8 * 1024);
      result.set(out, r * (nOut + 1));
      result[r * (nOut + 1) + nOut] = st;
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
  } else {
    throw new Error(`unknown mode ${mode} (eval or replay)`);
  }
})().catch((e) => {
  process.stderr.write(`node_run: ${e.message}\n`);
  process.exit(1);
});
