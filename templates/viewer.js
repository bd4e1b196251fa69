// The report's 3D viewer: reads model.glb (delivered by model.js as base64, so the page works
// from file:// without fetch), draws its parts with WebGL, coloured by a chosen figure; drag
// to orbit, wheel to zoom, shift-drag to pan, point at a part for its ID and figures.
// Plain WebGL 1, no libraries. Reports its state on #viewer-status (data-state, data-parts,
// data-triangles, data-pixels, and data-centre-part: the ID of the part
// under the canvas centre, found the way pointing finds it) so a headless browser can check that it drew.
(function () {
  "use strict";
  var status = document.getElementById("viewer-status");
  function say(state, text) {
    status.setAttribute("data-state", state);
    status.textContent = text;
  }
  function parseGlb(b64) {
    var raw = atob(b64);
    var bytes = new Uint8Array(raw.length);
    for (var i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
    var dv = new DataView(bytes.buffer);
    if (dv.getUint32(0, true) !== 0x46546c67) throw new Error("model.glb: not a binary glTF file");
    var jsonLen = dv.getUint32(12, true);
    var json = JSON.parse(new TextDecoder("utf-8").decode(bytes.subarray(20, 20 + jsonLen)));
    var bin = null;
    if (20 + jsonLen < bytes.length) {
      var binLen = dv.getUint32(20 + jsonLen, true);
      bin = bytes.buffer.slice(28 + jsonLen, 28 + jsonLen + binLen);
    }
    function accessor(k) {
      var a = json.accessors[k], v = json.bufferViews[a.bufferView];
      var n = a.count * (a.type === "VEC3" ? 3 : 1);
      var off = (v.byteOffset || 0) + (a.byteOffset || 0);
      return a.componentType === 5125 ? new Uint32Array(bin, off, n) : new Float32Array(bin, off, n);
    }
    var info = json.extras.panelize;
    var model = { figures: info.figures, parts: info.parts, position: null, normal: null, part: null, index: null };
    if (json.meshes && bin) {
      var prim = json.meshes[0].primitives[0];
      model.position = accessor(prim.attributes.POSITION);
      model.normal = accessor(prim.attributes.NORMAL);
      model.part = accessor(prim.attributes._PART);
      model.index = accessor(prim.indices);
    }
    return model;
  }
  // Viridis-like ramp, t in [0, 1].
  var RAMP = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
  function ramp(t) {
    t = Math.max(0, Math.min(1, t)) * (RAMP.length - 1);
    var k = Math.min(Math.floor(t), RAMP.length - 2), f = t - k, a = RAMP[k], b = RAMP[k + 1];
    return [0, 1, 2].map(function (c) { return (a[c] + f * (b[c] - a[c])) / 255; });
  }
  function fmt(v, unit) {
    if (v === null || v === undefined) return "—";
    var a = Math.abs(v), s;
    if (unit === "°") s = v.toFixed(3);
    else if (unit === "mm" || unit === "mm²") s = a >= 1e5 ? v.toExponential(3) : v.toFixed(2);
    else s = v === 0 ? "0" : (a < 1e-3 || a >= 1e4 ? v.toExponential(2) : v.toPrecision(4));
    return unit ? s + " " + unit : s;
  }
  function compile(gl, vs, fs) {
    function shader(type, src) {
      var s = gl.createShader(type);
      gl.shaderSource(s, src);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error("shader: " + gl.getShaderInfoLog(s));
      return s;
    }
    var p = gl.createProgram();
    gl.attachShader(p, shader(gl.VERTEX_SHADER, vs));
    gl.attachShader(p, shader(gl.FRAGMENT_SHADER, fs));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error("program: " + gl.getProgramInfoLog(p));
    return p;
  }
  var VS = "attribute vec3 p; attribute vec3 n; attribute vec3 c; attribute float id;" +
    "uniform mat4 m; uniform float hover; varying vec3 col; varying float lit; varying float hi;" +
    "void main() { gl_Position = m * vec4(p, 1.0); col = c; lit = abs(dot(normalize(n), normalize(vec3(0.35, 0.5, 0.8))));" +
    " hi = abs(id - hover) < 0.5 ? 1.0 : 0.0; }";
  var FS = "precision mediump float; varying vec3 col; varying float lit; varying float hi;" +
    "void main() { vec3 c = col * (0.45 + 0.55 * lit); gl_FragColor = vec4(mix(c, vec3(1.0, 0.35, 0.2), 0.6 * hi), 1.0); }";
  var PICK_VS = "attribute vec3 p; attribute float id; uniform mat4 m; varying vec3 code;" +
    "void main() { gl_Position = m * vec4(p, 1.0); float k = id + 1.0;" +
    " code = vec3(mod(k, 256.0), mod(floor(k / 256.0), 256.0), floor(k / 65536.0)) / 255.0; }";
  var PICK_FS = "precision highp float; varying vec3 code; void main() { gl_FragColor = vec4(code, 1.0); }";
  function mul(a, b) {
    var r = new Float32Array(16);
    for (var i = 0; i < 4; i++) for (var j = 0; j < 4; j++) {
      var s = 0;
      for (var k = 0; k < 4; k++) s += a[k * 4 + j] * b[i * 4 + k];
      r[i * 4 + j] = s;
    }
    return r;
  }
  function run() {
    if (!window.PANELIZE_MODEL_GLB) { say("missing", "model.js was not found beside report.html."); return; }
    var model = parseGlb(window.PANELIZE_MODEL_GLB);
    var canvas = document.getElementById("viewer-canvas");
    var select = document.getElementById("viewer-figure");
    var tip = document.getElementById("viewer-tip");
    var legend = document.getElementById("viewer-legend");
    status.setAttribute("data-parts", String(model.parts.length));
    if (!model.index) { status.setAttribute("data-triangles", "0"); say("empty", "The model has no parts to show."); return; }
    var gl = canvas.getContext("webgl", { antialias: true }) || canvas.getContext("experimental-webgl");
    if (!gl) { say("no-webgl", "This browser has no WebGL: open model.glb in a glTF viewer instead."); return; }
    var n = model.index.length;
    // Drawn without indices (every triangle has its own vertices), so WebGL 1 needs no extension.
    var pos = new Float32Array(3 * n), nrm = new Float32Array(3 * n), ids = new Float32Array(n);
    var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    for (var i = 0; i < n; i++) {
      var v = model.index[i];
      for (var c = 0; c < 3; c++) {
        var x = model.position[3 * v + c];
        pos[3 * i + c] = x; nrm[3 * i + c] = model.normal[3 * v + c];
        if (x < lo[c]) lo[c] = x;
        if (x > hi[c]) hi[c] = x;
      }
      ids[i] = model.part[v];
    }
    var centre = [0, 1, 2].map(function (c) { return 0.5 * (lo[c] + hi[c]); });
    var radius = 0.5 * Math.sqrt([0, 1, 2].reduce(function (s, c) { return s + (hi[c] - lo[c]) * (hi[c] - lo[c]); }, 0)) || 1;
    function buffer(data) {
      var b = gl.createBuffer();
      gl.bindBuffer(gl.ARRAY_BUFFER, b);
      gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
      return b;
    }
    var bPos = buffer(pos), bNrm = buffer(nrm), bId = buffer(ids), bCol = gl.createBuffer();
    var prog = compile(gl, VS, FS), pick = compile(gl, PICK_VS, PICK_FS);
    model.figures.forEach(function (f, k) {
      var o = document.createElement("option");
      o.value = String(k);
      o.textContent = f.name.replace(/_/g, " ") + (f.unit ? " (" + f.unit + ")" : "");
      select.appendChild(o);
    });
    function colour(k) {
      var f = model.figures[k], lo = f.min, hi = f.max;
      // Log scale for non-negative figures spanning decades (zeros at the smallest positive).
      var pos = model.parts.map(function (p) { return p.figures[k]; })
        .filter(function (v) { return v !== null && v > 0; });
      var least = pos.length ? pos.reduce(function (a, b) { return Math.min(a, b); }) : null;
      var log = lo !== null && lo >= 0 && least !== null && hi / least > 100;
      if (log) lo = least;
      var a = log ? Math.log(lo) : lo, b = log ? Math.log(hi) : hi;
      var col = new Float32Array(3 * n);
      var perPart = model.parts.map(function (p) {
        var v = p.figures[k];
        if (v === null || v === undefined || lo === null) return [0.6, 0.6, 0.6];
        var t = b > a ? ((log ? Math.log(Math.max(v, lo)) : v) - a) / (b - a) : 0.5;
        return ramp(t);
      });
      for (var i = 0; i < n; i++) {
        var c = perPart[ids[i]];
        col[3 * i] = c[0]; col[3 * i + 1] = c[1]; col[3 * i + 2] = c[2];
      }
      gl.bindBuffer(gl.ARRAY_BUFFER, bCol);
      gl.bufferData(gl.ARRAY_BUFFER, col, gl.STATIC_DRAW);
      var stops = [0, 0.25, 0.5, 0.75, 1].map(function (t) {
        var c = ramp(t).map(function (x) { return Math.round(255 * x); });
        return "rgb(" + c.join(",") + ") " + 100 * t + "%";
      });
      legend.innerHTML = "";
      var bar = document.createElement("span");
      bar.className = "bar";
      bar.style.background = "linear-gradient(to right, " + stops.join(", ") + ")";
      var l = document.createElement("span"), r = document.createElement("span");
      l.textContent = fmt(lo, f.unit);
      r.textContent = fmt(hi, f.unit) + (log ? " (log scale)" : "");
      legend.appendChild(l); legend.appendChild(bar); legend.appendChild(r);
    }
    var yaw = -0.6, pitch = 0.7, dist = 2.4 * radius, pan = [0, 0], hover = -1;
    function matrix() {
      var w = canvas.width, h = canvas.height, aspect = w / Math.max(h, 1);
      var cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
      // Camera frame (model z up): right, up and back (from the target towards the eye).
      var r = [cy, sy, 0], u = [-sp * sy, sp * cy, cp], b = [cp * sy, -cp * cy, sp];
      function dot(a) { return a[0] * centre[0] + a[1] * centre[1] + a[2] * centre[2]; }
      var view = new Float32Array([
        r[0], u[0], b[0], 0, r[1], u[1], b[1], 0, r[2], u[2], b[2], 0,
        pan[0] - dot(r), pan[1] - dot(u), -dot(b) - dist, 1]);
      var near = Math.max(dist - 2 * radius, dist * 0.01), far = dist + 2 * radius, f = 1 / Math.tan(0.35);
      var proj = new Float32Array([f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) / (near - far), -1,
        0, 0, 2 * far * near / (near - far), 0]);
      return mul(proj, view);
    }
    function attrib(p, name, b, size) {
      var loc = gl.getAttribLocation(p, name);
      if (loc < 0) return;
      gl.bindBuffer(gl.ARRAY_BUFFER, b);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, size, gl.FLOAT, false, 0, 0);
    }
    function resize() {
      var w = Math.max(1, Math.round(canvas.clientWidth * (window.devicePixelRatio || 1)));
      var h = Math.max(1, Math.round(canvas.clientHeight * (window.devicePixelRatio || 1)));
      if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
    }
    function draw(p, pickPass) {
      gl.viewport(0, 0, canvas.width, canvas.height);
      gl.clearColor(pickPass ? 0 : 0.97, pickPass ? 0 : 0.97, pickPass ? 0 : 0.98, 1);
      gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
      gl.enable(gl.DEPTH_TEST);
      gl.useProgram(p);
      for (var k = 0; k < 8; k++) gl.disableVertexAttribArray(k);
      attrib(p, "p", bPos, 3); attrib(p, "id", bId, 1);
      if (!pickPass) { attrib(p, "n", bNrm, 3); attrib(p, "c", bCol, 3); }
      gl.uniformMatrix4fv(gl.getUniformLocation(p, "m"), false, matrix());
      if (!pickPass) gl.uniform1f(gl.getUniformLocation(p, "hover"), hover);
      gl.drawArrays(gl.TRIANGLES, 0, n);
    }
    var pending = false;
    function render() {
      pending = false;
      resize();
      draw(prog, false);
    }
    function later() { if (!pending) { pending = true; requestAnimationFrame(render); } }
    function partAt(x, y) {
      resize();
      draw(pick, true);
      var px = new Uint8Array(4);
      gl.readPixels(Math.round(x), Math.round(canvas.height - 1 - y), 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
      draw(prog, false);
      return px[0] + 256 * px[1] + 65536 * px[2] - 1;
    }
    function showTip(k, ev) {
      if (k < 0 || k >= model.parts.length) { tip.hidden = true; return; }
      var p = model.parts[k];
      var rows = model.figures.map(function (f, j) {
        return "<tr><td>" + f.name.replace(/_/g, " ") + "</td><td>" + fmt(p.figures[j], f.unit) + "</td></tr>";
      });
      tip.innerHTML = "<b></b><table>" + rows.join("") + "</table>";
      tip.firstChild.textContent = p.id;
      var box = canvas.getBoundingClientRect();
      tip.style.left = (ev.clientX - box.left + 14) + "px";
      tip.style.top = (ev.clientY - box.top + 14) + "px";
      tip.hidden = false;
    }
    var drag = null;
    canvas.addEventListener("mousedown", function (e) { drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 }; e.preventDefault(); });
    window.addEventListener("mouseup", function () { drag = null; });
    canvas.addEventListener("contextmenu", function (e) { e.preventDefault(); });
    canvas.addEventListener("mousemove", function (e) {
      if (drag) {
        var dx = e.clientX - drag.x, dy = e.clientY - drag.y;
        drag.x = e.clientX; drag.y = e.clientY;
        if (drag.pan) { var s = dist / canvas.clientHeight; pan[0] += dx * s; pan[1] -= dy * s; }
        else { yaw -= dx * 0.01; pitch = Math.max(-1.55, Math.min(1.55, pitch + dy * 0.01)); }
        tip.hidden = true;
        later();
        return;
      }
      var box = canvas.getBoundingClientRect(), r = window.devicePixelRatio || 1;
      var k = partAt((e.clientX - box.left) * r, (e.clientY - box.top) * r);
      if (k !== hover) { hover = k; later(); }
      showTip(k, e);
    });
    canvas.addEventListener("mouseleave", function () { hover = -1; tip.hidden = true; later(); });
    canvas.addEventListener("wheel", function (e) {
      e.preventDefault();
      dist = Math.max(radius * 0.05, Math.min(radius * 50, dist * Math.exp(e.deltaY * 0.001)));
      later();
    }, { passive: false });
    select.addEventListener("change", function () { colour(Number(select.value)); later(); });
    window.addEventListener("resize", later);
    colour(0);
    render();
    // What was drawn: triangles, and the canvas pixels that are not background.
    var w = canvas.width, h = canvas.height, px = new Uint8Array(4 * w * h), drawn = 0;
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    for (var q = 0; q < w * h; q++) {
      if (Math.abs(px[4 * q] - 247) > 8 || Math.abs(px[4 * q + 2] - 250) > 8) drawn++;
    }
    status.setAttribute("data-triangles", String(n / 3));
    var mid = partAt(0.5 * w, 0.5 * h);
    status.setAttribute("data-centre-part", mid >= 0 && mid < model.parts.length ? model.parts[mid].id : "");
    status.setAttribute("data-pixels", String(drawn));
    say("drawn", model.parts.length + " parts, " + n / 3 + " triangles. Drag to turn, shift-drag to move, wheel to zoom; point at a part for its ID and figures.");
  }
  try { run(); } catch (e) { say("error", "Viewer: " + e.message); throw e; }
})();
