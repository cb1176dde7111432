/* render.js: the operator console's 3D view in plain WebGL 1 (no library, nothing fetched).
 *
 * Draws, in the inertial frame (z up on screen): a reference grid and axes, the base as a
 * shaded box (edge lengths SCT_MODEL.base_box, pose r_0, R_0), the arm as thick segments
 * base centroid -> joint 1 -> ... -> joint n -> end effector with joint markers, the
 * end-effector trail and the commanded line. Orbit by dragging, zoom with the wheel.
 *
 * Global SCTRender.View (a classic script: the page also works from file://).
 */
"use strict";

var SCTRender = (function () {
  // --- 4x4 matrices, column-major as WebGL takes them --------------------------------------
  function mul(a, b) {
    var o = new Float32Array(16);
    for (var c = 0; c < 4; c++)
      for (var r = 0; r < 4; r++) {
        var s = 0;
        for (var k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
        o[c * 4 + r] = s;
      }
    return o;
  }
  function perspective(fovy, aspect, near, far) {
    var f = 1 / Math.tan(fovy / 2), o = new Float32Array(16);
    o[0] = f / aspect; o[5] = f; o[10] = (far + near) / (near - far); o[11] = -1;
    o[14] = 2 * far * near / (near - far);
    return o;
  }
  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
  function norm(a) { return Math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }
  function unit(a) { var l = norm(a) || 1; return [a[0] / l, a[1] / l, a[2] / l]; }
  function lookAt(eye, target, up) {
    var f = unit(sub(target, eye)), s = unit(cross(f, up)), u = cross(s, f), o = new Float32Array(16);
    o[0] = s[0]; o[4] = s[1]; o[8] = s[2];
    o[1] = u[0]; o[5] = u[1]; o[9] = u[2];
    o[2] = -f[0]; o[6] = -f[1]; o[10] = -f[2];
    o[12] = -(s[0] * eye[0] + s[1] * eye[1] + s[2] * eye[2]);
    o[13] = -(u[0] * eye[0] + u[1] * eye[1] + u[2] * eye[2]);
    o[14] = f[0] * eye[0] + f[1] * eye[1] + f[2] * eye[2];
    o[15] = 1;
    return o;
  }
  /* columns ex, ey, ez (scaled) and the translation p */
  function frame(ex, ey, ez, p) {
    return new Float32Array([ex[0], ex[1], ex[2], 0, ey[0], ey[1], ey[2], 0, ez[0], ez[1], ez[2], 0, p[0], p[1], p[2], 1]);
  }
  function scaled(v, k) { return [v[0] * k, v[1] * k, v[2] * k]; }

  // --- meshes: [x y z nx ny nz] triangles ----------------------------------------------------
  function cubeMesh() {   // unit cube centred at the origin
    var v = [], faces = [[0, 1], [0, -1], [1, 1], [1, -1], [2, 1], [2, -1]];
    faces.forEach(function (f) {
      var ax = f[0], sg = f[1], a = (ax + 1) % 3, b = (ax + 2) % 3, quad = [[-1, -1], [1, -1], [1, 1], [-1, -1], [1, 1], [-1, 1]];
      quad.forEach(function (q) {
        var p = [0, 0, 0], n = [0, 0, 0];
        p[ax] = 0.5 * sg; p[a] = 0.5 * q[0] * sg; p[b] = 0.5 * q[1]; n[ax] = sg;
        v.push(p[0], p[1], p[2], n[0], n[1], n[2]);
      });
    });
    // counter-clockwise seen from outside: with back faces culled the box vanishes when the
    // camera is inside it instead of veiling the view
    for (var t = 0; t < v.length; t += 18) {
      var e1 = [v[t + 6] - v[t], v[t + 7] - v[t + 1], v[t + 8] - v[t + 2]];
      var e2 = [v[t + 12] - v[t], v[t + 13] - v[t + 1], v[t + 14] - v[t + 2]];
      var c = cross(e1, e2);
      if (c[0] * v[t + 3] + c[1] * v[t + 4] + c[2] * v[t + 5] < 0)
        for (var k = 0; k < 6; k++) { var tmp = v[t + 6 + k]; v[t + 6 + k] = v[t + 12 + k]; v[t + 12 + k] = tmp; }
    }
    return new Float32Array(v);
  }
  function cylinderMesh(k) {   // radius 1, z from 0 to 1, side only
    var v = [];
    for (var i = 0; i < k; i++) {
      var a0 = 2 * Math.PI * i / k, a1 = 2 * Math.PI * (i + 1) / k;
      var c0 = Math.cos(a0), s0 = Math.sin(a0), c1 = Math.cos(a1), s1 = Math.sin(a1);
      v.push(c0, s0, 0, c0, s0, 0, c1, s1, 0, c1, s1, 0, c1, s1, 1, c1, s1, 0,
             c0, s0, 0, c0, s0, 0, c1, s1, 1, c1, s1, 0, c0, s0, 1, c0, s0, 0);
    }
    return new Float32Array(v);
  }
  function sphereMesh(nl, nm) {   // radius 1
    var v = [];
    function pt(i, j) {
      var th = Math.PI * i / nl, ph = 2 * Math.PI * j / nm;
      var p = [Math.sin(th) * Math.cos(ph), Math.sin(th) * Math.sin(ph), Math.cos(th)];
      v.push(p[0], p[1], p[2], p[0], p[1], p[2]);
    }
    for (var i = 0; i < nl; i++)
      for (var j = 0; j < nm; j++) {
        pt(i, j); pt(i + 1, j); pt(i + 1, j + 1);
        pt(i, j); pt(i + 1, j + 1); pt(i, j + 1);
      }
    return new Float32Array(v);
  }

  var MESH_VS = "attribute vec3 p; attribute vec3 n; uniform mat4 M, VP; varying vec3 vn;" +
    "void main(){ vn = mat3(M) * n; gl_Position = VP * M * vec4(p, 1.0); }";
  var MESH_FS = "precision mediump float; varying vec3 vn; uniform vec3 color, light; uniform float alpha;" +
    "void main(){ vec3 nn = normalize(vn); float d = abs(dot(nn, light));" +
    " gl_FragColor = vec4(color * (0.35 + 0.65 * d), alpha); }";
  var LINE_VS = "attribute vec3 p; uniform mat4 VP; uniform float size;" +
    "void main(){ gl_Position = VP * vec4(p, 1.0); gl_PointSize = size; }";
  var LINE_FS = "precision mediump float; uniform vec4 color; void main(){ gl_FragColor = color; }";

  var COLORS = {
    base: [0.72, 0.74, 0.80], link: [0.93, 0.55, 0.16], joint: [0.20, 0.35, 0.75],
    ee: [0.85, 0.15, 0.20], trail: [0.05, 0.50, 0.20, 1], line: [0.75, 0.55, 0.85, 1],
    grid: [0.80, 0.82, 0.86, 1], edge: [0.35, 0.38, 0.45, 1], x: [0.85, 0.20, 0.20, 1], y: [0.20, 0.65, 0.25, 1], z: [0.20, 0.35, 0.85, 1],
  };
  var TRAIL_MAX = 20000;

  function View(canvas, opts) {
    var gl = canvas.getContext("webgl", { antialias: true, preserveDrawingBuffer: true });
    if (!gl) throw new Error("WebGL is not available in this browser");
    this.gl = gl;
    this.canvas = canvas;
    this.opts = opts || {};
    this.yaw = -0.9; this.pitch = 0.45; this.dist = 3; this.target = [0, 0, 0];
    this.trail = new Float32Array(3 * TRAIL_MAX);
    this.trailLen = 0;
    this.line = null;
    this.mesh = this._program(MESH_VS, MESH_FS, ["p", "n"], ["M", "VP", "color", "light", "alpha"]);
    this.lines = this._program(LINE_VS, LINE_FS, ["p"], ["VP", "color", "size"]);
    this.cube = this._buffer(cubeMesh());
    this.cyl = this._buffer(cylinderMesh(12));
    this.sphere = this._buffer(sphereMesh(8, 12));
    this.dyn = gl.createBuffer();
    this.trailBuf = gl.createBuffer();
    this.trailDirty = true;
    this._grid(1);
    this._controls();
    gl.enable(gl.DEPTH_TEST);
    gl.depthFunc(gl.LEQUAL);   // the trail, drawn after the commanded line, shows on it
  }

  View.prototype._program = function (vs, fs, attrs, unis) {
    var gl = this.gl, p = gl.createProgram();
    [[gl.VERTEX_SHADER, vs], [gl.FRAGMENT_SHADER, fs]].forEach(function (s) {
      var sh = gl.createShader(s[0]);
      gl.shaderSource(sh, s[1]);
      gl.compileShader(sh);
      if (!gl.getShaderParameter(sh, gl.COMPILE_STATUS)) throw new Error("shader: " + gl.getShaderInfoLog(sh));
      gl.attachShader(p, sh);
    });
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error("program: " + gl.getProgramInfoLog(p));
    var o = { prog: p, a: {}, u: {} };
    attrs.forEach(function (a) { o.a[a] = gl.getAttribLocation(p, a); });
    unis.forEach(function (u) { o.u[u] = gl.getUniformLocation(p, u); });
    return o;
  };

  View.prototype._buffer = function (data) {
    var gl = this.gl, b = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, b);
    gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
    return { buf: b, count: data.length / 6 };
  };

  /* grid in the plane z = z0 (below the robot) of half-width h, with x/y/z axes at the origin */
  View.prototype._grid = function (h) {
    var g = [], step = Math.pow(10, Math.floor(Math.log10(h))) / 2, m = Math.ceil(h / step), z = this.gridZ || 0;
    for (var i = -m; i <= m; i++) {
      g.push(i * step, -m * step, z, i * step, m * step, z, -m * step, i * step, z, m * step, i * step, z);
    }
    this.gridVerts = new Float32Array(g);
    this.axisLen = h / 2;
    this.gridStep = step;
  };

  function bounds(points) {
    var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    points.forEach(function (p) { for (var k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], p[k]); hi[k] = Math.max(hi[k], p[k]); } });
    return { lo: lo, hi: hi, c: [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2], r: Math.max(norm(sub(hi, lo)) / 2, 0.05) };
  }

  /* at reset: the camera on the arm (its points); the grid under the whole scene (arm and base
   * box corners), the links' thickness from the arm's size */
  View.prototype.fit = function (arm, all) {
    var a = bounds(arm), s = bounds(arm.concat(all));
    this.target = a.c;
    this.dist = 4.5 * a.r;
    this.gridZ = s.lo[2] - 0.1 * s.r;
    this.linkRadius = 0.025 * a.r;
    this._grid(1.2 * s.r);
  };

  View.prototype._controls = function () {
    var self = this, drag = null;
    this.canvas.addEventListener("pointerdown", function (e) {
      drag = { x: e.clientX, y: e.clientY };
      self.canvas.setPointerCapture(e.pointerId);
    });
    this.canvas.addEventListener("pointermove", function (e) {
      if (!drag) return;
      self.yaw -= 0.01 * (e.clientX - drag.x);
      self.pitch = Math.max(-1.5, Math.min(1.5, self.pitch + 0.01 * (e.clientY - drag.y)));
      drag = { x: e.clientX, y: e.clientY };
    });
    ["pointerup", "pointercancel"].forEach(function (ev) { self.canvas.addEventListener(ev, function () { drag = null; }); });
    this.canvas.addEventListener("wheel", function (e) {
      e.preventDefault();
      self.dist *= Math.exp(0.001 * e.deltaY);
    }, { passive: false });
  };

  View.prototype.clearTrail = function () { this.trailLen = 0; this.trailDirty = true; };

  /* append an end-effector point to the trail (the oldest half is dropped when full) */
  View.prototype.addTrail = function (p) {
    if (this.trailLen === TRAIL_MAX) {
      this.trail.copyWithin(0, 3 * (TRAIL_MAX / 2));
      this.trailLen = TRAIL_MAX / 2;
    }
    this.trail.set(p, 3 * this.trailLen);
    this.trailLen++;
    this.trailDirty = true;
  };

  /* the commanded line: through p0 along unit direction d (null: none) */
  View.prototype.setLine = function (p0, d) { this.line = p0 && d ? { p0: p0.slice(), d: d.slice() } : null; };

  View.prototype._drawMesh = function (m, M, color) {
    var gl = this.gl, P = this.mesh;
    gl.bindBuffer(gl.ARRAY_BUFFER, m.buf);
    gl.vertexAttribPointer(P.a.p, 3, gl.FLOAT, false, 24, 0);
    gl.vertexAttribPointer(P.a.n, 3, gl.FLOAT, false, 24, 12);
    gl.uniformMatrix4fv(P.u.M, false, M);
    gl.uniform3fv(P.u.color, color);
    gl.drawArrays(gl.TRIANGLES, 0, m.count);
  };

  View.prototype._drawLines = function (buf, data, count, mode, color) {
    var gl = this.gl, P = this.lines;
    gl.bindBuffer(gl.ARRAY_BUFFER, buf);
    if (data) gl.bufferData(gl.ARRAY_BUFFER, data, gl.DYNAMIC_DRAW);
    gl.vertexAttribPointer(P.a.p, 3, gl.FLOAT, false, 12, 0);
    gl.uniform4fv(P.u.color, color);
    gl.drawArrays(mode, 0, count);
  };

  /* scene: {r_0: [3], R_0: [9] row-major, joints: [[3] x n], p_e: [3], box: [a, b, c]} */
  View.prototype.draw = function (scene) {
    var gl = this.gl, cv = this.canvas, dpr = window.devicePixelRatio || 1;
    var w = Math.max(1, Math.round(cv.clientWidth * dpr)), h = Math.max(1, Math.round(cv.clientHeight * dpr));
    if (cv.width !== w || cv.height !== h) { cv.width = w; cv.height = h; }
    gl.viewport(0, 0, w, h);
    gl.clearColor(0.97, 0.97, 0.98, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);

    var t = this.target, cp = Math.cos(this.pitch);
    var eye = [t[0] + this.dist * cp * Math.cos(this.yaw), t[1] + this.dist * cp * Math.sin(this.yaw), t[2] + this.dist * Math.sin(this.pitch)];
    var VP = mul(perspective(0.8, w / h, this.dist / 100, this.dist * 20), lookAt(eye, t, [0, 0, 1]));
    var light = unit(sub(eye, t));
    light = unit([light[0] + 0.3, light[1] - 0.2, light[2] + 0.6]);

    // lines: grid, axes, trail, commanded line
    gl.useProgram(this.lines.prog);
    gl.enableVertexAttribArray(this.lines.a.p);
    gl.uniformMatrix4fv(this.lines.u.VP, false, VP);
    gl.uniform1f(this.lines.u.size, 1);
    this._drawLines(this.dyn, this.gridVerts, this.gridVerts.length / 3, gl.LINES, COLORS.grid);
    var L = this.axisLen, z0 = this.gridZ || 0;
    this._drawLines(this.dyn, new Float32Array([0, 0, z0, L, 0, z0]), 2, gl.LINES, COLORS.x);
    this._drawLines(this.dyn, new Float32Array([0, 0, z0, 0, L, z0]), 2, gl.LINES, COLORS.y);
    this._drawLines(this.dyn, new Float32Array([0, 0, z0, 0, 0, z0 + L]), 2, gl.LINES, COLORS.z);
    if (this.line) {
      var p0 = this.line.p0, d = this.line.d, s = 2 * this.axisLen;
      this._drawLines(this.dyn, new Float32Array([p0[0] - s * d[0], p0[1] - s * d[1], p0[2] - s * d[2],
        p0[0] + s * d[0], p0[1] + s * d[1], p0[2] + s * d[2]]), 2, gl.LINES, COLORS.line);
    }
    if (this.trailLen > 1) {
      gl.bindBuffer(gl.ARRAY_BUFFER, this.trailBuf);
      if (this.trailDirty) {
        gl.bufferData(gl.ARRAY_BUFFER, this.trail.subarray(0, 3 * this.trailLen), gl.DYNAMIC_DRAW);
        this.trailDirty = false;
      }
      this._drawLines(this.trailBuf, null, this.trailLen, gl.LINE_STRIP, COLORS.trail);
      // WebGL lines are one pixel wide: the samples as points make the trail stand out
      gl.uniform1f(this.lines.u.size, 3 * (window.devicePixelRatio || 1));
      this._drawLines(this.trailBuf, null, this.trailLen, gl.POINTS, COLORS.trail);
    }
    gl.disableVertexAttribArray(this.lines.a.p);

    // meshes: base box, links, joints, end effector
    gl.useProgram(this.mesh.prog);
    gl.enableVertexAttribArray(this.mesh.a.p);
    gl.enableVertexAttribArray(this.mesh.a.n);
    gl.uniformMatrix4fv(this.mesh.u.VP, false, VP);
    gl.uniform3fv(this.mesh.u.light, light);
    gl.uniform1f(this.mesh.u.alpha, 1);
    var pts = [scene.r_0].concat(scene.joints, [scene.p_e]);
    var rad = this.linkRadius || 0.02, self = this;
    for (var i = 0; i + 1 < pts.length; i++) {
      var a = pts[i], e = pts[i + 1], dz = sub(e, a), len = norm(dz);
      if (!(len > 1e-9)) continue;
      var ez = scaled(dz, 1 / len), tmp = Math.abs(ez[0]) < 0.9 ? [1, 0, 0] : [0, 1, 0];
      var ex = unit(cross(tmp, ez)), ey = cross(ez, ex);
      this._drawMesh(this.cyl, frame(scaled(ex, rad), scaled(ey, rad), scaled(ez, len), a), COLORS.link);
    }
    scene.joints.forEach(function (p) {
      var k = 1.8 * rad;
      self._drawMesh(self.sphere, frame([k, 0, 0], [0, k, 0], [0, 0, k], p), COLORS.joint);
    });
    var k = 2.2 * rad;
    this._drawMesh(this.sphere, frame([k, 0, 0], [0, k, 0], [0, 0, k], scene.p_e), COLORS.ee);
    // the base last and translucent: the arm inside or behind it stays visible
    var R = scene.R_0, b = scene.box;
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
    gl.depthMask(false);
    gl.enable(gl.CULL_FACE);
    gl.uniform1f(this.mesh.u.alpha, 0.3);
    this._drawMesh(this.cube, frame(scaled([R[0], R[3], R[6]], b[0]), scaled([R[1], R[4], R[7]], b[1]),
      scaled([R[2], R[5], R[8]], b[2]), scene.r_0), COLORS.base);
    gl.uniform1f(this.mesh.u.alpha, 1);
    gl.disable(gl.CULL_FACE);
    gl.depthMask(true);
    gl.disable(gl.BLEND);
    gl.disableVertexAttribArray(this.mesh.a.p);
    gl.disableVertexAttribArray(this.mesh.a.n);

    // the base box's edges
    var c = boxCorners(scene.r_0, R, b), e = [];
    [[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7], [0, 4], [1, 5], [2, 6], [3, 7]].forEach(function (ij) {
      e.push(c[ij[0]][0], c[ij[0]][1], c[ij[0]][2], c[ij[1]][0], c[ij[1]][1], c[ij[1]][2]);
    });
    gl.useProgram(this.lines.prog);
    gl.enableVertexAttribArray(this.lines.a.p);
    this._drawLines(this.dyn, new Float32Array(e), 24, gl.LINES, COLORS.edge);
    gl.disableVertexAttribArray(this.lines.a.p);
  };

  /* the 8 corners of the box of edge lengths b at r with attitude R (row-major) */
  function boxCorners(r, R, b) {
    var out = [];
    [-0.5, 0.5].forEach(function (x) { [-0.5, 0.5].forEach(function (y) { [-0.5, 0.5].forEach(function (z) {
      var l = [x * b[0], y * b[1], z * b[2]];
      out.push([0, 1, 2].map(function (i) { return r[i] + R[3 * i] * l[0] + R[3 * i + 1] * l[1] + R[3 * i + 2] * l[2]; }));
    }); }); });
    return out;
  }

  return { View: View, TRAIL_MAX: TRAIL_MAX, boxCorners: boxCorners };
})();
