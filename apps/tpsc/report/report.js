// The page of `tpsc report` (docs/report.md): everything is drawn here from the JSON that the
// command embedded (#tpsc-data); the 3-D view imports the bundled three.js (#three-src) from a
// blob URL, so the file works from disk with no network.
(function () {
  'use strict';
  const D = JSON.parse(document.getElementById('tpsc-data').textContent);
  const M = D.metrics || {};
  const main = document.getElementById('main');
  main.textContent = '';
  const SVG = 'http://www.w3.org/2000/svg';
  const STATE_COLORS = { tracking: '#2ca02c', degraded: '#ff9f1a', lost: '#d62728' };
  const cursors = [];  // plots' frame cursors: functions of a stamp

  function el(tag, attrs, ...kids) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (k === 'class') e.className = v;
      else if (k === 'text') e.textContent = v;
      else e.setAttribute(k, v);
    }
    for (const k of kids) if (k != null) e.append(k);
    return e;
  }
  function svg(tag, attrs) {
    const e = document.createElementNS(SVG, tag);
    for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
    return e;
  }
  function fmt(v, digits) {
    if (typeof v !== 'number') return v == null ? '' : String(v);
    if (!isFinite(v)) return String(v);
    if (digits != null) return v.toFixed(digits);
    if (Number.isInteger(v)) return String(v);
    const a = Math.abs(v);
    return a >= 1000 ? v.toFixed(0) : a >= 1 ? v.toFixed(3) : v.toPrecision(4);
  }
  function get(obj, path) {
    let o = obj;
    for (const k of path.split('.')) {
      if (o == null || typeof o !== 'object') return undefined;
      o = o[k];
    }
    return o;
  }
  function section(title, id) {
    const s = el('section', { id });
    s.append(el('h2', { text: title }));
    main.append(s);
    return s;
  }

  // ---- header and notes
  document.title = 'tpsc report: ' + (M.pipeline || 'run');
  main.append(el('h1', { text: 'tpsc run: ' + (M.pipeline || '?') }));
  main.append(el('div', {
    class: 'sub',
    text: [M.file && ('pipeline ' + M.file), M.seed != null && ('seed ' + M.seed),
      M.frames != null && (M.frames + ' frames'), M.status && ('status ' + M.status),
      D.run_dir, 'page written ' + D.generated + ' by tpsc ' + D.version].filter(Boolean).join(' · ')
  }));
  if (D.notes && D.notes.length) {
    const ul = el('ul', { class: 'notes', id: 'notes' });
    for (const n of D.notes) ul.append(el('li', { text: n }));
    main.append(ul);
  }

  // ---- metrics
  const ms = section('Metrics', 'metrics');
  {
    const rows = [
      ['frames', M.frames], ['status', M.status], ['frames/s (whole run)', M.fps],
      ['frames/s after frame 0', M.fps_after_first], ['wall time [s]', M.wall_s], ['seed', M.seed]];
    const t = el('table', { id: 'run-table' });
    t.append(el('tr', {}, el('th', { text: 'run' }), el('th', { text: '' })));
    for (const [k, v] of rows) if (v != null) t.append(el('tr', {}, el('td', { text: k }), el('td', { text: fmt(v) })));
    ms.append(t);
  }
  const evals = D.evaluations || [];
  if (evals.length) {
    const keys = [
      ['frames scored', 'frames', 0], ['RMS x [mm]', 'rms_mm.x', 3], ['RMS y [mm]', 'rms_mm.y', 3],
      ['RMS z [mm]', 'rms_mm.z', 3], ['RMS roll [deg]', 'rms_deg.roll', 3],
      ['RMS pitch [deg]', 'rms_deg.pitch', 3], ['RMS yaw [deg]', 'rms_deg.yaw', 3],
      ['mean / max translation [mm]', ['mean_mm', 'max_mm'], 3],
      ['mean / max rotation [deg]', ['mean_deg', 'max_deg'], 3],
      ['tracked fraction', 'tracked_fraction', 3],
      ['states tracking / degraded / lost', ['states.tracking', 'states.degraded', 'states.lost'], 0],
      ['particles min / avg / max', ['particles.min', 'particles.avg', 'particles.max'], 1],
      ['free DoF avg', 'free_dof.avg', 2]];
    const t = el('table', { id: 'metrics-table' });
    const head = el('tr', {}, el('th', { text: 'tracking' }));
    for (const e of evals) head.append(el('th', { text: e.name }));
    t.append(head);
    for (const [label, path, digits] of keys) {
      const tr = el('tr', {}, el('td', { text: label }));
      for (const e of evals) {
        const node = get(M, 'nodes.' + e.name) || {};
        const paths = Array.isArray(path) ? path : [path];
        const vals = paths.map((p) => get(node, p));
        tr.append(el('td', { text: vals.every((v) => v == null) ? '' : vals.map((v) => fmt(v, digits)).join(' / ') }));
      }
      t.append(tr);
    }
    ms.append(el('h3', { text: 'Against the ground truth' }), t);
  }
  {
    const flat = [];
    (function walk(o, prefix) {
      for (const [k, v] of Object.entries(o)) {
        if (v && typeof v === 'object' && !Array.isArray(v)) walk(v, prefix + k + '.');
        else flat.push([prefix + k, Array.isArray(v) ? v.join(', ') : v]);
      }
    })(M, '');
    const t = el('table', { class: 'kv' });
    for (const [k, v] of flat) t.append(el('tr', {}, el('td', { text: k }), el('td', { text: fmt(v) })));
    ms.append(el('details', {}, el('summary', { text: 'all of metrics.json (' + flat.length + ' values)' }), t));
  }

  // ---- SVG line plots
  // Round tick values, and the decimals that write them exactly.
  function nice(lo, hi, n) {
    const span = hi - lo || 1;
    const raw = span / n, mag = Math.pow(10, Math.floor(Math.log10(raw)));
    const step = [1, 2, 5, 10].map((f) => f * mag).find((s) => s >= raw) || raw;
    const ticks = [];
    for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step) ticks.push(+v.toPrecision(12));
    ticks.decimals = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
    return ticks;
  }
  const tickText = (t, ticks) => (Math.abs(t) < 1e-12 ? '0' : t.toFixed(ticks.decimals));
  function plot(o) {
    const W = o.width || 372, H = o.height || 230, m = { l: 56, r: 12, t: 24, b: 36 };
    let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
    for (const s of o.series)
      for (let i = 0; i < s.x.length; ++i) {
        const x = s.x[i], y = s.y[i];
        if (!isFinite(x) || !isFinite(y)) continue;
        x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
      }
    if (!isFinite(x0)) { x0 = 0; x1 = 1; y0 = 0; y1 = 1; }
    if (o.zero) y0 = Math.min(0, y0);
    if (y1 - y0 < 1e-12) { y0 -= 0.5; y1 += 0.5; }
    const py = (y1 - y0) * 0.05; y0 -= o.zero && y0 === 0 ? 0 : py; y1 += py;
    if (x1 - x0 < 1e-12) { x0 -= 0.5; x1 += 0.5; }
    const pw = W - m.l - m.r, ph = H - m.t - m.b;
    if (o.equal) {  // same metres per pixel on both axes (the top view)
      const sx = (x1 - x0) / pw, sy = (y1 - y0) / ph, s = Math.max(sx, sy);
      const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
      x0 = cx - s * pw / 2; x1 = cx + s * pw / 2; y0 = cy - s * ph / 2; y1 = cy + s * ph / 2;
    }
    const X = (x) => m.l + (x - x0) / (x1 - x0) * pw, Y = (y) => m.t + ph - (y - y0) / (y1 - y0) * ph;
    const root = svg('svg', { class: 'plot', width: W, height: H, viewBox: `0 0 ${W} ${H}` });
    if (o.id) root.setAttribute('id', o.id);
    const yt = nice(y0, y1, 5), xt = nice(x0, x1, 5);
    for (const t of yt) {
      root.append(svg('line', { class: 'gridline', x1: m.l, x2: m.l + pw, y1: Y(t), y2: Y(t) }));
      const tx = svg('text', { x: m.l - 4, y: Y(t) + 4, 'text-anchor': 'end' }); tx.textContent = tickText(t, yt); root.append(tx);
    }
    for (const t of xt) {
      root.append(svg('line', { class: 'gridline', x1: X(t), x2: X(t), y1: m.t, y2: m.t + ph }));
      const tx = svg('text', { x: X(t), y: m.t + ph + 14, 'text-anchor': 'middle' }); tx.textContent = tickText(t, xt); root.append(tx);
    }
    root.append(svg('rect', { class: 'axis', x: m.l, y: m.t, width: pw, height: ph, fill: 'none' }));
    const title = svg('text', { class: 'title', x: m.l, y: 15 }); title.textContent = o.title; root.append(title);
    const xl = svg('text', { x: m.l + pw / 2, y: H - 4, 'text-anchor': 'middle' }); xl.textContent = o.xlabel; root.append(xl);
    const yl = svg('text', { x: 12, y: m.t + ph / 2, 'text-anchor': 'middle', transform: `rotate(-90 12 ${m.t + ph / 2})` });
    yl.textContent = o.ylabel; root.append(yl);
    let lx = m.l + pw;
    for (const s of o.series.slice().reverse()) {
      let d = '', pen = false;
      for (let i = 0; i < s.x.length; ++i) {
        if (!isFinite(s.x[i]) || !isFinite(s.y[i])) { pen = false; continue; }
        d += (pen ? 'L' : 'M') + X(s.x[i]).toFixed(1) + ' ' + Y(s.y[i]).toFixed(1);
        pen = true;
      }
      root.append(svg('path', { d, fill: 'none', stroke: s.color, 'stroke-width': s.width || 1.5,
        'stroke-dasharray': s.dash || '' }));
      const label = svg('text', { x: lx - 4, y: m.t + 12, 'text-anchor': 'end', fill: s.color });
      label.textContent = s.name; label.style.fill = s.color; root.append(label);
      lx -= 8 + 6.5 * s.name.length;
    }
    if (o.cursor) {
      const c = svg('line', { class: 'cursor', y1: m.t, y2: m.t + ph, x1: -10, x2: -10 });
      root.append(c);
      cursors.push((x) => {
        const px = isFinite(x) && x >= x0 && x <= x1 ? X(x) : -10;
        c.setAttribute('x1', px); c.setAttribute('x2', px);
      });
    }
    return root;
  }

  // ---- errors and trajectories
  if (evals.length) {
    const es = section('Error over time', 'errors');
    const ts = section('Trajectories: estimated vs true', 'trajectories');
    for (const e of evals) {
      if (evals.length > 1) { es.append(el('h3', { text: e.name })); ts.append(el('h3', { text: e.name })); }
      const c = e.errors;
      if (c && c.stamp && c.stamp.length) {
        const g = el('div', { class: 'grid' });
        g.append(plot({ title: 'translation error |t_est − t_true|', xlabel: 't [s]', ylabel: 'mm', zero: true, cursor: true,
          id: 'plot-err-t', series: [{ name: 'error', x: c.stamp, y: c.et_mm, color: '#1f77b4' }] }));
        g.append(plot({ title: 'rotation error angle(R_true⁻¹ R_est)', xlabel: 't [s]', ylabel: 'deg', zero: true, cursor: true,
          id: 'plot-err-r', series: [{ name: 'error', x: c.stamp, y: c.er_deg, color: '#ff7f0e' }] }));
        g.append(plot({ title: 'translation error per axis', xlabel: 't [s]', ylabel: 'mm', cursor: true,
          series: [{ name: 'x', x: c.stamp, y: c.ex_mm, color: '#d62728' }, { name: 'y', x: c.stamp, y: c.ey_mm, color: '#2ca02c' },
            { name: 'z', x: c.stamp, y: c.ez_mm, color: '#1f77b4' }] }));
        g.append(plot({ title: 'rotation error per axis', xlabel: 't [s]', ylabel: 'deg', cursor: true,
          series: [{ name: 'roll', x: c.stamp, y: c.eroll_deg, color: '#d62728' }, { name: 'pitch', x: c.stamp, y: c.epitch_deg, color: '#2ca02c' },
            { name: 'yaw', x: c.stamp, y: c.eyaw_deg, color: '#1f77b4' }] }));
        if (c.particles)
          g.append(plot({ title: 'particles', xlabel: 't [s]', ylabel: 'particles', zero: true, cursor: true,
            series: [{ name: 'K', x: c.stamp, y: c.particles, color: '#8250df' }] }));
        es.append(g);
      } else {
        es.append(el('p', { class: 'sub', text: e.name + ': no per-frame errors (no ground truth, or errors.csv missing)' }));
      }
      const est = e.trajectory || [], gt = e.groundtruth || [];
      if (est.length || gt.length) {
        const col = (rows, k) => rows.map((r) => r[k]);
        const g = el('div', { class: 'grid' });
        ['x', 'y', 'z'].forEach((axis, k) => {
          const series = [];
          if (gt.length) series.push({ name: 'true', x: col(gt, 0), y: col(gt, k + 1), color: '#303030', width: 2 });
          if (est.length) series.push({ name: 'estimate', x: col(est, 0), y: col(est, k + 1), color: '#d62728' });
          g.append(plot({ title: axis + ' over time', xlabel: 't [s]', ylabel: axis + ' [m]', series, cursor: true }));
        });
        const top = [];
        if (gt.length) top.push({ name: 'true', x: col(gt, 1), y: col(gt, 2), color: '#303030', width: 2 });
        if (est.length) top.push({ name: 'estimate', x: col(est, 1), y: col(est, 2), color: '#d62728' });
        g.append(plot({ title: 'top view (x, y)', xlabel: 'x [m]', ylabel: 'y [m]', series: top, equal: true, id: 'plot-top' }));
        ts.append(g);
      } else {
        ts.append(el('p', { class: 'sub', text: e.name + ': no trajectory files' }));
      }
    }
  }

  // ---- per-stage timing
  if (M.stages && typeof M.stages === 'object') {
    const s = section('Per-stage timing', 'timing');
    const stages = Object.entries(M.stages).sort((a, b) => (b[1].mean_ms || 0) - (a[1].mean_ms || 0));
    const maxMean = Math.max(1e-9, ...stages.map(([, v]) => v.mean_ms || 0));
    const t = el('table', { id: 'timing-table' });
    t.append(el('tr', {}, ...['stage', 'type', 'calls', 'mean ms', 'median ms', 'max ms', 'total ms', ''].map((h) => el('th', { text: h }))));
    let sum = 0;
    for (const [name, v] of stages) {
      sum += v.mean_ms || 0;
      const bar = el('div', { class: 'bar' });
      bar.style.width = (100 * (v.mean_ms || 0) / maxMean).toFixed(1) + '%';
      t.append(el('tr', {}, el('td', { text: name }), el('td', { text: v.type || '' }), el('td', { text: fmt(v.calls) }),
        el('td', { text: fmt(v.mean_ms, 3) }), el('td', { text: fmt(v.median_ms, 3) }), el('td', { text: fmt(v.max_ms, 3) }),
        el('td', { text: fmt(v.total_ms, 1) }), el('td', { class: 'barcell' }, bar)));
    }
    t.append(el('tr', {}, el('td', { text: 'all stages' }), el('td'), el('td'), el('td', { text: fmt(sum, 3) })));
    s.append(t);
    if (M.prefetch_nodes && M.prefetch_nodes.length)
      s.append(el('p', { class: 'sub', text: 'prefetched in a thread of their own: ' + M.prefetch_nodes.join(', ') +
        ' (the frame loop waited ' + fmt(get(M, 'prefetch_wait_ms.median'), 3) + ' ms/frame, median)' }));
  }

  // ---- 3-D view
  const done = () => { document.body.dataset.ready = '1'; };
  const S = D.scene;
  const threeSrc = document.getElementById('three-src').textContent;
  if (!S || !threeSrc.trim()) {
    document.body.dataset.view = 'none';
    done();
    return;
  }
  const vs = section('3-D view', 'scene');
  main.insertBefore(vs, document.getElementById('metrics').nextSibling);
  const view = el('div', { id: 'view' });
  const legend = el('div', { class: 'legend' });
  const sw = (c, text) => { const s = el('span', { class: 'swatch' }); s.style.background = c; return [s, text]; };
  legend.append('model at the estimate, by state:', ...sw(STATE_COLORS.tracking, 'tracking'),
    ...sw(STATE_COLORS.degraded, 'degraded'), ...sw(STATE_COLORS.lost, 'lost'), ...sw('#3b82f6', 'model at the true pose'));
  view.append(legend);
  const slider = el('input', { type: 'range', id: 'frame', min: 0, max: Math.max(0, S.frames.length - 1), value: 0, step: 1 });
  const play = el('button', { id: 'play', type: 'button', text: 'play' });
  const label = el('span', { id: 'frame-label' });
  const checks = {};
  const check = (key, text) => {
    const c = el('input', { type: 'checkbox', id: 'show-' + key });
    c.checked = true; checks[key] = c;
    return el('label', {}, c, ' ' + text);
  };
  vs.append(view, el('div', { class: 'controls' }, play, slider, label),
    el('div', { class: 'controls' }, check('scene', 'scene cloud'), check('estimate', 'estimate'),
      check('truth', 'ground truth'), check('paths', 'paths'),
      el('span', { class: 'sub', text: 'drag: orbit · shift-drag: pan · wheel: zoom · ' + S.frames.length +
        ' frames, ' + S.frames.reduce((a, f) => a + f.count, 0) + ' scene points, ' + (S.model.points || 0) +
        ' model points (' + (S.model.name || 'model') + ')' })));

  async function inflate(b64) {
    const bin = atob((b64 || '').trim()), u8 = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; ++i) u8[i] = bin.charCodeAt(i);
    if (!u8.length) return u8;
    const stream = new Blob([u8]).stream().pipeThrough(new DecompressionStream('deflate'));
    return new Uint8Array(await new Response(stream).arrayBuffer());
  }
  // Points as tpsc.sink.scene_recorder writes them: int16 mm x y z (little endian), then r g b.
  function decode(u8) {
    const n = Math.floor(u8.length / 9);
    const pos = new Float32Array(3 * n), col = new Uint8Array(3 * n);
    const dv = new DataView(u8.buffer, u8.byteOffset, u8.byteLength);
    for (let i = 0; i < n; ++i) {
      for (let k = 0; k < 3; ++k) pos[3 * i + k] = dv.getInt16(9 * i + 2 * k, true) / 1000;
      col[3 * i] = u8[9 * i + 6]; col[3 * i + 1] = u8[9 * i + 7]; col[3 * i + 2] = u8[9 * i + 8];
    }
    return { pos, col, n };
  }
  const errorsByFrame = new Map();
  if (evals.length && evals[0].errors && evals[0].errors.frame) {
    const c = evals[0].errors;
    c.frame.forEach((f, i) => errorsByFrame.set(f, { t: c.et_mm[i], r: c.er_deg[i] }));
  }

  (async function () {
    let THREE, cloudBytes, modelBytes;
    try {
      const src = await inflate(threeSrc);
      cloudBytes = await inflate(S.points_deflate_b64);
      modelBytes = await inflate(S.model_deflate_b64);
      const url = URL.createObjectURL(new Blob([src], { type: 'text/javascript' }));
      THREE = await import(url);
      URL.revokeObjectURL(url);
    } catch (err) {
      view.replaceWith(el('p', { class: 'notes', text: 'no 3-D view: three.js did not load (' + err + ')' }));
      document.body.dataset.view = 'failed';
      return done();
    }
    let renderer;
    try {
      renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    } catch (err) {
      view.replaceWith(el('p', { class: 'notes', text: 'no 3-D view: this browser has no WebGL (' + err.message + ')' }));
      document.body.dataset.view = 'no-webgl';
      return done();
    }
    renderer.setPixelRatio(Math.min(2, window.devicePixelRatio || 1));
    view.prepend(renderer.domElement);
    const scene = new THREE.Scene();
    scene.background = new THREE.Color(0x20242a);
    const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 100);
    camera.up.set(0, 0, 1);  // the world is z up (docs/synthetic.md)

    const cloud = decode(cloudBytes);
    const cg = new THREE.BufferGeometry();
    cg.setAttribute('position', new THREE.BufferAttribute(cloud.pos, 3));
    cg.setAttribute('color', new THREE.BufferAttribute(cloud.col, 3, true));
    const cloudPts = new THREE.Points(cg, new THREE.PointsMaterial({ size: 0.014, vertexColors: true }));
    cloudPts.frustumCulled = false;
    scene.add(cloudPts);

    const model = decode(modelBytes);
    const mg = new THREE.BufferGeometry();
    mg.setAttribute('position', new THREE.BufferAttribute(model.pos, 3));
    const estMat = new THREE.PointsMaterial({ size: 0.007, color: STATE_COLORS.tracking });
    const estObj = new THREE.Group();
    estObj.add(new THREE.Points(mg, estMat), new THREE.AxesHelper(Math.max(0.05, S.model.radius || 0.1)));
    const gtObj = new THREE.Points(mg, new THREE.PointsMaterial({ size: 0.007, color: 0x3b82f6, transparent: true, opacity: 0.6 }));
    scene.add(estObj, gtObj);

    const path = (key, color) => {
      const p = S.frames.filter((f) => f[key]).map((f) => new THREE.Vector3(...f[key].t));
      if (p.length < 2) return null;
      const line = new THREE.Line(new THREE.BufferGeometry().setFromPoints(p), new THREE.LineBasicMaterial({ color }));
      scene.add(line);
      return line;
    };
    const paths = [path('groundtruth', 0x7ea6e0), path('estimate', 0xe07e7e)].filter(Boolean);

    // Orbit about the middle of the object's path, from where the whole path and the object are
    // seen (the cloud's extent would be the room's).
    const poses = S.frames.map((f) => f.estimate || f.groundtruth).filter(Boolean);
    const target = new THREE.Vector3();
    for (const p of poses) target.add(new THREE.Vector3(...p.t));
    if (poses.length) target.divideScalar(poses.length);
    let radius = S.model.radius || 0.1;
    for (const p of poses) radius = Math.max(radius, target.distanceTo(new THREE.Vector3(...p.t)) + (S.model.radius || 0.1));
    radius = Math.min(3, Math.max(0.25, radius));
    const orbit = { az: -Math.PI / 2 + 0.5, el: 0.55, dist: radius * 2.6 };
    const place = () => {
      const c = Math.cos(orbit.el);
      camera.position.set(target.x + orbit.dist * c * Math.cos(orbit.az), target.y + orbit.dist * c * Math.sin(orbit.az),
        target.z + orbit.dist * Math.sin(orbit.el));
      camera.lookAt(target);
    };
    let renders = 0;
    const render = () => {
      place();
      renderer.render(scene, camera);
      view.dataset.renders = String(++renders);
    };
    const resize = () => {
      const w = view.clientWidth, h = view.clientHeight;
      renderer.setSize(w, h);
      camera.aspect = w / Math.max(1, h);
      camera.updateProjectionMatrix();
      render();
    };
    let drag = null;
    view.addEventListener('pointerdown', (e) => { drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey }; view.setPointerCapture(e.pointerId); });
    view.addEventListener('pointerup', () => { drag = null; });
    view.addEventListener('pointermove', (e) => {
      if (!drag) return;
      const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      drag.x = e.clientX; drag.y = e.clientY;
      if (drag.pan) {
        const right = new THREE.Vector3().subVectors(camera.position, target).cross(camera.up).normalize();
        const s = orbit.dist / view.clientHeight;
        target.addScaledVector(right, dx * s).addScaledVector(camera.up, dy * s);
      } else {
        orbit.az -= dx * 0.008;
        orbit.el = Math.max(-1.5, Math.min(1.5, orbit.el + dy * 0.008));
      }
      render();
    });
    view.addEventListener('wheel', (e) => {
      e.preventDefault();
      orbit.dist = Math.max(0.05, Math.min(20, orbit.dist * Math.exp(e.deltaY * 0.001)));
      render();
    }, { passive: false });

    const setPose = (obj, p) => {
      obj.visible = !!p;
      if (!p) return;
      obj.position.set(p.t[0], p.t[1], p.t[2]);
      obj.quaternion.set(p.q[0], p.q[1], p.q[2], p.q[3]);
    };
    let current = -1;
    const show = (i) => {
      i = Math.max(0, Math.min(S.frames.length - 1, i | 0));
      current = i;
      const f = S.frames[i];
      cg.setDrawRange(f.first, f.count);
      cloudPts.visible = checks.scene.checked;
      setPose(estObj, f.estimate);
      setPose(gtObj, f.groundtruth);
      estObj.visible = estObj.visible && checks.estimate.checked;
      gtObj.visible = gtObj.visible && checks.truth.checked;
      for (const p of paths) p.visible = checks.paths.checked;
      const state = f.estimate ? f.estimate.state : 'none';
      estMat.color.set(STATE_COLORS[state] || '#999999');
      slider.value = String(i);
      label.textContent = '';
      const err = errorsByFrame.get(f.index);
      label.append('frame ' + f.index + ' / ' + S.frames[S.frames.length - 1].index + ', t = ' + f.stamp.toFixed(3) + ' s, ',
        el('span', { class: 'state-' + state, text: state }),
        f.estimate ? ', ' + f.estimate.particles + ' particles' : '',
        err ? ', error ' + fmt(err.t, 2) + ' mm / ' + fmt(err.r, 2) + ' deg' : '', ', ' + f.count + ' points');
      view.dataset.frame = String(f.index);
      view.dataset.state = state;
      for (const c of cursors) c(f.stamp);
      render();
    };
    slider.addEventListener('input', () => show(+slider.value));
    for (const c of Object.values(checks)) c.addEventListener('change', () => show(current));
    let timer = null;
    const stop = () => { clearInterval(timer); timer = null; play.textContent = 'play'; };
    play.addEventListener('click', () => {
      if (timer) return stop();
      play.textContent = 'pause';
      if (current >= S.frames.length - 1) show(0);
      const dt = S.frames.length > 1 ? Math.max(10, 1000 * (S.frames[S.frames.length - 1].stamp - S.frames[0].stamp) / (S.frames.length - 1)) : 33;
      timer = setInterval(() => (current >= S.frames.length - 1 ? stop() : show(current + 1)), dt);
    });
    window.addEventListener('resize', resize);
    document.body.dataset.view = '3d';
    resize();
    show(0);
    done();
  })();
})();
