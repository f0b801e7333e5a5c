// isocull haptic-pen viewer (thesis ch. 8, §8.5): the pen, its virtual environment and the
// reaction force in 3-D, driven live by the server (GET /state, POST /hand, POST /reset) or
// replaying a recorded run inlined in the page. Units cm, s, N; y is vertical (up), as in the
// device's base frame and in three.js.
//
// start(THREE, {mode: 'live'}) or start(THREE, {mode: 'replay', record: {env, frame_dt, frames}}).
// window.isocull = {mode, setHand(centre, axis, engaged), lastSnapshot, hand, ready, ...}.

const HOME = [0, 0, 20];            // pen centre at home (cm)
const HALF = 7;                     // centre to tip (cm)
const WORKSPACE = [6, 3.75, 3.75];  // the device's workspace for the centre: HOME ± these
const MAX_TILT = 40 * Math.PI / 180;
const ARROW_CM_PER_N = 1.0;         // force arrows: 1 cm per N
const ARROW_MAX_CM = 15;
const TRACE_S = 5;                  // trace window (s)
const POLL_MS = 30;
const SEND_MS = 20;

const $ = (id) => document.getElementById(id);
const isVec = (v) => Array.isArray(v) && v.length === 3 && v.every((x) => typeof x === 'number' && isFinite(x));
const norm = (v) => Math.hypot(v[0], v[1], v[2]);
const fmt = (x, d = 2) => (typeof x === 'number' && isFinite(x) ? x.toFixed(d) : '–');
const fmtv = (v, d = 2) => (isVec(v) ? `(${fmt(v[0], d)}, ${fmt(v[1], d)}, ${fmt(v[2], d)})` : '–');
const clamp = (x, lo, hi) => Math.min(hi, Math.max(lo, x));

export function start(THREE, opts = {}) {
  const mode = opts.mode === 'replay' ? 'replay' : 'live';
  const api = {
    mode, ready: false, lastSnapshot: null, frameCount: 0, webgl: false,
    hand: { centre: HOME.slice(), axis: [0, 1, 0], engaged: false },
  };
  window.isocull = api;
  const message = (text) => { $('message').textContent = text || ''; };
  $('mode').textContent = mode === 'replay' ? '(replay)' : '(live)';
  $('arrow-scale').textContent = String(1 / ARROW_CM_PER_N);

  // ---- renderer, camera, lights ------------------------------------------------------------
  const canvas = $('view');
  let renderer = null;
  try {
    renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    renderer.setPixelRatio(Math.min(2, window.devicePixelRatio || 1));
    api.webgl = true;
  } catch (err) {
    message(`WebGL is not available (${err && err.message}): the 3-D view is off; the numbers still update.`);
  }
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x1d2128);
  const camera = new THREE.PerspectiveCamera(38, 1, 0.5, 2000);
  scene.add(new THREE.HemisphereLight(0xdfe8ff, 0x30343c, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(20, 40, 60);
  scene.add(sun);

  // orbit: spherical coordinates about a target; azimuth 0 = the user's side (+z, facing −z)
  let floorY = null; // the box floor's height, for the lead's drop line
  const orbit = { target: new THREE.Vector3(0, -3, 20), radius: 60, az: 0.35, el: 0.42, framed: false };
  const placeCamera = () => {
    const { target: t, radius: r, az, el } = orbit;
    camera.position.set(t.x + r * Math.cos(el) * Math.sin(az), t.y + r * Math.sin(el), t.z + r * Math.cos(el) * Math.cos(az));
    camera.lookAt(t);
    camera.updateMatrixWorld();
  };
  const frameBox = (lo, hi) => {
    orbit.target.set((lo[0] + hi[0]) / 2, lo[1] + 0.4 * (hi[1] - lo[1]), (lo[2] + hi[2]) / 2);
    orbit.radius = 1.65 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
    orbit.framed = true;
  };
  const resize = () => {
    const w = window.innerWidth, h = window.innerHeight;
    camera.aspect = w / Math.max(1, h);
    camera.updateProjectionMatrix();
    if (renderer) renderer.setSize(w, h, false);
  };
  window.addEventListener('resize', resize);
  resize();

  // ---- the pen -----------------------------------------------------------------------------
  const LEAD = 1.6;
  const pen = new THREE.Group();
  const body = new THREE.Mesh(new THREE.CylinderGeometry(0.45, 0.45, 1, 24),
    new THREE.MeshStandardMaterial({ color: 0xe8c547, roughness: 0.55, metalness: 0.05 }));
  const lead = new THREE.Mesh(new THREE.ConeGeometry(0.45, LEAD, 24),
    new THREE.MeshStandardMaterial({ color: 0xff5a36, roughness: 0.4, emissive: 0x401000 }));
  lead.rotation.x = Math.PI; // apex down, at the group's origin (t1)
  lead.position.y = LEAD / 2;
  const cap = new THREE.Mesh(new THREE.SphereGeometry(0.5, 20, 12),
    new THREE.MeshStandardMaterial({ color: 0x6c8ebf, roughness: 0.5 }));
  pen.add(body, lead, cap);
  scene.add(pen);
  const Y = new THREE.Vector3(0, 1, 0);
  const placePen = (t1, t2) => {
    const d = new THREE.Vector3(t2[0] - t1[0], t2[1] - t1[1], t2[2] - t1[2]);
    const L = Math.max(d.length(), LEAD + 0.1);
    pen.position.set(t1[0], t1[1], t1[2]);
    pen.quaternion.setFromUnitVectors(Y, d.normalize());
    body.scale.y = L - LEAD;
    body.position.y = LEAD + (L - LEAD) / 2;
    cap.position.y = L;
  };

  // the lead's drop line and shadow on the box floor (depth cue)
  const dropGeom = new THREE.BufferGeometry().setAttribute('position', new THREE.Float32BufferAttribute(new Float32Array(6), 3));
  const drop = new THREE.Line(dropGeom, new THREE.LineBasicMaterial({ color: 0xff5a36, transparent: true, opacity: 0.5 }));
  const shadow = new THREE.Mesh(new THREE.CircleGeometry(0.6, 24),
    new THREE.MeshBasicMaterial({ color: 0x0b0d10, transparent: true, opacity: 0.45, depthWrite: false }));
  shadow.rotation.x = -Math.PI / 2;
  drop.visible = shadow.visible = false;
  scene.add(drop, shadow);
  const placeDrop = (t1) => {
    drop.visible = shadow.visible = floorY !== null;
    if (floorY === null) return;
    const p = dropGeom.attributes.position;
    p.setXYZ(0, t1[0], t1[1], t1[2]);
    p.setXYZ(1, t1[0], floorY + 0.02, t1[2]);
    p.needsUpdate = true;
    dropGeom.computeBoundingSphere();
    shadow.position.set(t1[0], floorY + 0.015, t1[2]);
  };

  // the hand target (live): a thin translucent pen
  const ghostGeom = new THREE.BufferGeometry().setAttribute('position', new THREE.Float32BufferAttribute(new Float32Array(6), 3));
  const ghost = new THREE.Line(ghostGeom, new THREE.LineBasicMaterial({ color: 0x7fb2ff, transparent: true, opacity: 0.8 }));
  const ghostDot = new THREE.Mesh(new THREE.SphereGeometry(0.35, 12, 8),
    new THREE.MeshBasicMaterial({ color: 0x7fb2ff, transparent: true, opacity: 0.8 }));
  ghost.visible = ghostDot.visible = mode === 'live';
  scene.add(ghost, ghostDot);
  const placeGhost = () => {
    const { centre: c, axis: a } = api.hand;
    const p = ghostGeom.attributes.position;
    p.setXYZ(0, c[0] - HALF * a[0], c[1] - HALF * a[1], c[2] - HALF * a[2]);
    p.setXYZ(1, c[0] + HALF * a[0], c[1] + HALF * a[1], c[2] + HALF * a[2]);
    p.needsUpdate = true;
    ghostGeom.computeBoundingSphere();
    const lt = [c[0] - HALF * a[0], c[1] - HALF * a[1], c[2] - HALF * a[2]];
    ghostDot.position.set(lt[0], lt[1], lt[2]);
    ghostDot.material.opacity = api.hand.engaged ? 0.9 : 0.35;
    ghost.material.opacity = api.hand.engaged ? 0.9 : 0.35;
  };

  // the device workspace of the lead tip with the pen vertical (faint)
  const leadWorkspace = new THREE.LineSegments(
    new THREE.EdgesGeometry(new THREE.BoxGeometry(2 * WORKSPACE[0], 2 * WORKSPACE[1], 2 * WORKSPACE[2])),
    new THREE.LineBasicMaterial({ color: 0x56607a, transparent: true, opacity: 0.55 }));
  leadWorkspace.position.set(HOME[0], HOME[1] - HALF, HOME[2]);
  scene.add(leadWorkspace);

  // reaction-force arrows at the tips
  const mkArrow = () => {
    const mat = new THREE.MeshBasicMaterial({ color: 0xffb454, depthTest: false, transparent: true, opacity: 0.95 });
    const shaft = new THREE.Mesh(new THREE.CylinderGeometry(0.13, 0.13, 1, 10), mat);
    const head = new THREE.Mesh(new THREE.ConeGeometry(0.42, 1, 16), mat);
    const a = new THREE.Group();
    a.add(shaft, head);
    a.traverse((o) => { o.renderOrder = 10; }); // drawn over the pen and the floor
    a.userData = { shaft, head, mat };
    a.visible = false;
    scene.add(a);
    return a;
  };
  const arrows = [mkArrow(), mkArrow()];
  const placeArrow = (arrow, at, f) => {
    const m = isVec(f) ? norm(f) : 0;
    if (!(m > 0.02) || !isVec(at)) { arrow.visible = false; return; }
    const len = Math.max(0.3, Math.min(ARROW_MAX_CM, m * ARROW_CM_PER_N));
    const headLen = Math.min(1.3, 0.4 * len);
    const { shaft, head, mat } = arrow.userData;
    shaft.scale.y = len - headLen;
    shaft.position.y = (len - headLen) / 2;
    head.scale.set(headLen / 1.3, headLen, headLen / 1.3);
    head.position.y = len - headLen / 2;
    arrow.position.set(at[0], at[1], at[2]);
    arrow.quaternion.setFromUnitVectors(Y, new THREE.Vector3(f[0] / m, f[1] / m, f[2] / m));
    mat.color.setHex(m * ARROW_CM_PER_N > ARROW_MAX_CM ? 0xff3030 : 0xffb454);
    arrow.visible = true;
  };

  // ---- the environment: whatever the scene has of the parts below; unknown keys are ignored --
  // box {lo, hi}; workspace {lo, hi}; marks / cuts / trench: points or strokes of [x, y, z, ...];
  // button {centre, size, depth} or {footprint: [x_lo, x_hi, z_lo, z_hi], floor, height, depth,
  // pressed}; brain {centre, radii} or {surface: {x, z, y: [[...]]}}; excavator {joints} or
  // machine + arm {pivot, elbow, teeth} (machine frame: (X, Y, Z) = scale·(x, y − ground_y,
  // z − swing_z)) with ground_y and mounds [[X, Z, volume], ...].
  const envGroups = {};
  const envKeys = {};
  const disposeTree = (obj) => obj.traverse((o) => {
    if (o.geometry) o.geometry.dispose();
    if (o.material) (Array.isArray(o.material) ? o.material : [o.material]).forEach((m) => m.dispose());
  });
  const setGroup = (name, obj) => {
    if (envGroups[name]) { scene.remove(envGroups[name]); disposeTree(envGroups[name]); }
    envGroups[name] = obj;
    if (obj) scene.add(obj);
  };
  const isPt = (p) => Array.isArray(p) && p.length >= 3 && isVec(p.slice(0, 3));
  const isBox = (b) => b && isVec(b.lo) && isVec(b.hi);
  const num = (x) => typeof x === 'number' && isFinite(x);
  const wireBox = (lo, hi, color, opacity = 1) => {
    const s = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    const m = new THREE.LineSegments(new THREE.EdgesGeometry(new THREE.BoxGeometry(s[0], s[1], s[2])),
      new THREE.LineBasicMaterial({ color, transparent: opacity < 1, opacity }));
    m.position.set((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2);
    return m;
  };
  const solidBox = (lo, hi, color, opacity = 1) => {
    const s = [hi[0] - lo[0], Math.max(1e-3, hi[1] - lo[1]), hi[2] - lo[2]];
    const m = new THREE.Mesh(new THREE.BoxGeometry(s[0], s[1], s[2]),
      new THREE.MeshStandardMaterial({ color, roughness: 0.5, transparent: opacity < 1, opacity }));
    m.position.set((lo[0] + hi[0]) / 2, lo[1] + s[1] / 2, (lo[2] + hi[2]) / 2);
    return m;
  };
  const floorPlane = (x0, x1, z0, z1, y, color, opacity, grid) => {
    const g = new THREE.Group();
    const sx = x1 - x0, sz = z1 - z0;
    const plane = new THREE.Mesh(new THREE.PlaneGeometry(sx, sz),
      new THREE.MeshStandardMaterial({ color, roughness: 0.9, transparent: true, opacity, side: THREE.DoubleSide, depthWrite: false }));
    plane.rotation.x = -Math.PI / 2;
    plane.position.set((x0 + x1) / 2, y, (z0 + z1) / 2);
    g.add(plane);
    if (grid) {
      const big = Math.max(sx, sz);
      const gh = new THREE.GridHelper(big, Math.max(1, Math.round(big)), 0x7c8799, 0x5d6778);
      gh.position.set((x0 + x1) / 2, y + 0.01, (z0 + z1) / 2);
      gh.scale.set(sx / big, 1, sz / big);
      g.add(gh);
    }
    return g;
  };
  // machine frame (m) → device (cm)
  const fromMachine = (m, P) => [P[0] / m.scale, P[1] / m.scale + m.ground_y, P[2] / m.scale + m.swing_z];
  const parts = [
    ['box', (sc) => sc.box, (b) => {
      floorY = null;
      if (!isBox(b)) return null;
      const { lo, hi } = b;
      floorY = lo[1];
      const g = floorPlane(lo[0], hi[0], lo[2], hi[2], lo[1], 0x4a5568, 0.6, true);
      g.add(wireBox(lo, hi, 0xaab4c8));
      return g;
    }],
    ['workspace', (sc) => sc.workspace, (w) => {
      if (!isBox(w)) return null;
      return wireBox(w.lo, w.hi, 0x8f9bb3, 0.7);
    }],
    ['marks', (sc) => sc.marks, (v) => strokes(v, 0x111318, 0.03)],
    ['cuts', (sc) => sc.cuts, (v) => strokes(v, 0xd0233c, 0.03)],
    ['trench', (sc) => sc.trench, (v) => strokes(v, 0x6b4a2b, 0.0)],
    ['button', (sc) => sc.button, (b) => {
      if (!b || typeof b !== 'object') return null;
      const pressed = !!(b.pressed || b.clicked || b.down);
      const color = pressed ? 0x3ccf6e : 0xd94a4a;
      if (Array.isArray(b.footprint) && b.footprint.length === 4 && b.footprint.every(num) && num(b.floor)) {
        const [x0, x1, z0, z1] = b.footprint;
        const top = b.floor + (num(b.height) ? b.height : 1) - (num(b.depth) ? b.depth : 0);
        return solidBox([x0, b.floor, z0], [x1, top, z1], color, 0.92);
      }
      if (!isVec(b.centre)) return null;
      let sx = 2, sz = 2;
      if (num(b.size)) sx = sz = b.size;
      else if (Array.isArray(b.size) && b.size.every(num)) { sx = b.size[0]; sz = b.size[b.size.length - 1]; }
      const h = num(b.depth) && b.depth > 0 ? b.depth : 0.5;
      const c = b.centre;
      return solidBox([c[0] - sx / 2, c[1] - h / 2, c[2] - sz / 2], [c[0] + sx / 2, c[1] + h / 2, c[2] + sz / 2], color, 0.92);
    }],
    ['brain', (sc) => sc.brain, (b) => {
      if (!b || typeof b !== 'object') return null;
      const mat = new THREE.MeshStandardMaterial({ color: 0xe89aa8, roughness: 0.7, transparent: true, opacity: 0.75, side: THREE.DoubleSide });
      const s = b.surface;
      if (s && Array.isArray(s.x) && Array.isArray(s.z) && Array.isArray(s.y) && s.y.length === s.z.length) {
        const nx = s.x.length, nz = s.z.length;
        const base = b.params && num(b.params.floor) ? b.params.floor : Math.min(...s.y.flat().filter(num));
        const pos = [], idx = [];
        for (let j = 0; j < nz; j++) for (let i = 0; i < nx; i++) pos.push(s.x[i], num(s.y[j][i]) ? s.y[j][i] : base, s.z[j]);
        const up = (k) => pos[3 * k + 1] > base + 1e-6;
        for (let j = 0; j + 1 < nz; j++) {
          for (let i = 0; i + 1 < nx; i++) {
            const a = j * nx + i, b2 = a + 1, c = a + nx, d = c + 1;
            if (up(a) || up(b2) || up(c)) idx.push(a, c, b2);
            if (up(b2) || up(c) || up(d)) idx.push(b2, c, d);
          }
        }
        const g = new THREE.BufferGeometry();
        g.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
        g.setIndex(idx);
        g.computeVertexNormals();
        return new THREE.Mesh(g, mat);
      }
      if (!isVec(b.centre)) return null;
      const r = isVec(b.radii) ? b.radii : [1, 1, 1].map(() => (num(b.radius) ? b.radius : num(b.radii) ? b.radii : 3));
      const m = new THREE.Mesh(new THREE.SphereGeometry(1, 40, 24), mat);
      m.scale.set(r[0], r[1], r[2]);
      m.position.set(b.centre[0], b.centre[1], b.centre[2]);
      return m;
    }],
    ['excavator', (sc) => (sc.excavator || (sc.machine && sc.arm ? { machine: sc.machine, arm: sc.arm, mounds: sc.mounds, ground_y: sc.ground_y, workspace: sc.workspace } : undefined)), (e) => {
      if (!e || typeof e !== 'object') return null;
      const g = new THREE.Group();
      const boomMat = new THREE.MeshStandardMaterial({ color: 0xf0a020, roughness: 0.5, metalness: 0.2 });
      const jointMat = new THREE.MeshStandardMaterial({ color: 0x333844, roughness: 0.6 });
      const m = e.machine;
      const framed = m && ['scale', 'ground_y', 'swing_z'].every((k) => num(m[k])) && m.scale > 0;
      let joints = Array.isArray(e.joints) ? e.joints.filter(isVec) : [];
      if (!joints.length && framed && e.arm) {
        const a = e.arm;
        joints = [[0, m.ground_y, m.swing_z], a.pivot, a.elbow, a.teeth].filter(isVec).map((p, k) => (k === 0 ? p : fromMachine(m, p)));
      }
      if (framed) { // the cabin on its swing axis, the ground, the mounds
        const gy = num(e.ground_y) ? e.ground_y : m.ground_y;
        const h = num(m.pivot_h) ? m.pivot_h / m.scale : 3;
        const cabin = new THREE.Mesh(new THREE.BoxGeometry(2.6, h, 2.6), new THREE.MeshStandardMaterial({ color: 0xd08a10, roughness: 0.6 }));
        cabin.position.set(0, gy + h / 2, m.swing_z);
        if (e.arm && num(e.arm.swing)) cabin.rotation.y = e.arm.swing;
        g.add(cabin);
        const ws = isBox(e.workspace) ? e.workspace : { lo: [-6, 0, m.swing_z], hi: [6, 0, m.swing_z + 12] };
        const z0 = Math.min(ws.lo[2], m.swing_z - 3), z1 = ws.hi[2] + 1;
        g.add(floorPlane(ws.lo[0] - 1, ws.hi[0] + 1, z0, z1, gy, 0x8a6a45, 0.55, false));
        for (const mo of Array.isArray(e.mounds) ? e.mounds : []) {
          if (!Array.isArray(mo) || mo.length < 3 || !mo.every(num)) continue;
          const r = Math.max(0.3, Math.cbrt(Math.max(0, mo[2])) / m.scale * 0.8);
          const s = new THREE.Mesh(new THREE.SphereGeometry(r, 20, 10, 0, 2 * Math.PI, 0, Math.PI / 2),
            new THREE.MeshStandardMaterial({ color: 0x7a5530, roughness: 1 }));
          s.position.set(mo[0] / m.scale, gy, mo[1] / m.scale + m.swing_z);
          s.scale.y = 0.6;
          g.add(s);
        }
      }
      for (let i = 0; i < joints.length; i++) {
        const p = new THREE.Vector3(...joints[i]);
        const s = new THREE.Mesh(new THREE.SphereGeometry(0.5, 16, 10), jointMat);
        s.position.copy(p);
        g.add(s);
        if (i + 1 < joints.length) {
          const d = new THREE.Vector3(...joints[i + 1]).sub(p);
          const L = d.length();
          if (L < 1e-6) continue;
          const c = new THREE.Mesh(new THREE.CylinderGeometry(0.35, 0.35, L, 12), boomMat);
          c.position.copy(p).addScaledVector(d, 0.5);
          c.quaternion.setFromUnitVectors(Y, d.normalize());
          g.add(c);
        }
      }
      return g.children.length ? g : null;
    }],
  ];
  // points [[x,y,z,...],...] (consecutive ones under 1 cm apart joined) or strokes [[[x,y,z,...],...],...]
  function strokes(list, color, lift) {
    if (!Array.isArray(list) || list.length === 0) return null;
    const nested = Array.isArray(list[0]) && Array.isArray(list[0][0]);
    const lines = nested ? list : [list];
    const pts = [], segs = [];
    for (const line of lines) {
      if (!Array.isArray(line)) continue;
      let prev = null;
      for (const p of line) {
        if (!isPt(p)) { prev = null; continue; }
        pts.push(p[0], p[1] + lift, p[2]);
        if (prev && (nested || Math.hypot(p[0] - prev[0], p[1] - prev[1], p[2] - prev[2]) < 1.0)) {
          segs.push(prev[0], prev[1] + lift, prev[2], p[0], p[1] + lift, p[2]);
        }
        prev = p;
      }
    }
    if (!pts.length) return null;
    const g = new THREE.Group();
    const pg = new THREE.BufferGeometry().setAttribute('position', new THREE.Float32BufferAttribute(pts, 3));
    g.add(new THREE.Points(pg, new THREE.PointsMaterial({ color, size: 3, sizeAttenuation: false })));
    if (segs.length) {
      const sg = new THREE.BufferGeometry().setAttribute('position', new THREE.Float32BufferAttribute(segs, 3));
      g.add(new THREE.LineSegments(sg, new THREE.LineBasicMaterial({ color })));
    }
    return g;
  }
  let shownScene = null, sceneInfo = '';
  const updateEnvironment = (sc) => {
    if (!sc || typeof sc !== 'object' || sc === shownScene) return;
    shownScene = sc;
    if (!orbit.framed) { // the box; else the workspace with the pen's reach (and the machine); else home
      if (isBox(sc.box)) frameBox(sc.box.lo, sc.box.hi);
      else if (isBox(sc.workspace)) {
        const lo = sc.workspace.lo.slice(), hi = sc.workspace.hi.slice();
        lo[1] -= HALF; hi[1] += HALF;
        if (sc.machine && num(sc.machine.swing_z)) { lo[2] = Math.min(lo[2], sc.machine.swing_z - 2); orbit.az = 1.0; }
        frameBox(lo, hi);
      } else frameBox([HOME[0] - 8, HOME[1] - HALF - 4, HOME[2] - 8], [HOME[0] + 8, HOME[1] + HALF + 4, HOME[2] + 8]);
    }
    leadWorkspace.visible = !isBox(sc.workspace);
    for (const [name, select, build] of parts) {
      let value;
      try { value = select(sc); } catch (err) { value = undefined; }
      const key = value === undefined ? '' : JSON.stringify(value);
      if (envKeys[name] === key) continue;
      envKeys[name] = key;
      let obj = null;
      try { obj = value === undefined || value === null ? null : build(value); } catch (err) { console.warn(`scene.${name}:`, err); }
      setGroup(name, obj);
    }
    // the scene's plain numbers, flags and words (clicks, marks, soil, ...) in the status panel
    const info = [];
    for (const [k, v] of Object.entries(sc)) {
      if (k === 'environment' || k === 'kinematic') continue;
      if (num(v)) info.push(`${k} ${Number.isInteger(v) ? v : fmt(v, 3)}`);
      else if (typeof v === 'boolean' || (typeof v === 'string' && v.length < 24)) info.push(`${k} ${v}`);
      if (info.length >= 10) break;
    }
    if (sc.button && typeof sc.button === 'object' && num(sc.button.clicks)) info.push(`clicks ${sc.button.clicks}`);
    sceneInfo = info.join(' · ');
  };

  // ---- the status line ---------------------------------------------------------------------
  const showSnapshot = (s) => {
    api.lastSnapshot = s;
    if (!s) return;
    updateEnvironment(s.scene);
    if (isVec(s.t1) && isVec(s.t2)) { placePen(s.t1, s.t2); placeDrop(s.t1); }
    placeArrow(arrows[0], s.t1, s.f1);
    placeArrow(arrows[1], s.t2, s.f2);
    const f = isVec(s.f) ? norm(s.f) : (isVec(s.f1) && isVec(s.f2) ? norm([s.f1[0] + s.f2[0], s.f1[1] + s.f2[1], s.f1[2] + s.f2[2]]) : NaN);
    $('force').textContent = `${fmt(f, 3)} N`;
    $('force').dataset.value = String(f);
    $('time').textContent = `${fmt(s.t, 3)} s`;
    $('tip').textContent = fmtv(s.t1);
    $('f1').textContent = isVec(s.f1) ? `${fmt(norm(s.f1))} N` : '–';
    $('f2').textContent = isVec(s.f2) ? `${fmt(norm(s.f2))} N` : '–';
    if (s.env) $('env').textContent = s.env;
    $('scene-info').textContent = (num(s.fault) && s.fault !== 0 ? `controller fault ${s.fault} · ` : '') + sceneInfo;
    if (mode === 'replay' && s.hand && isVec(s.hand.centre)) { // the recorded hand target
      api.hand = { centre: s.hand.centre, axis: isVec(s.hand.axis) ? s.hand.axis : (isVec(s.axis) ? s.axis : [0, 1, 0]),
        engaged: s.hand.engaged !== false };
      ghost.visible = ghostDot.visible = true;
      placeGhost();
    }
    if (s.viewer) {
      $('rt').textContent = `real-time ×${fmt(s.viewer.realtime, 2)}`;
      if (s.viewer.error) message(s.viewer.error);
    }
  };

  // ---- the trace: |f| and the lead's height over the last TRACE_S s -------------------------
  const trace = $('trace');
  const tctx = trace.getContext('2d');
  let samples = []; // {t, f, y}
  const sampleOf = (s) => ({
    t: s.t, y: isVec(s.t1) ? s.t1[1] : NaN,
    f: isVec(s.f) ? norm(s.f) : NaN,
  });
  const drawTrace = (list) => {
    const W = trace.width, H = trace.height, L = 34, R = 38, T = 16, B = 18;
    tctx.clearRect(0, 0, W, H);
    tctx.fillStyle = '#15181e';
    tctx.fillRect(0, 0, W, H);
    tctx.font = '10.5px system-ui, sans-serif';
    if (!list.length) return;
    const t1 = list[list.length - 1].t, t0 = t1 - TRACE_S;
    list = list.filter((p) => p.t >= t0);
    const fs = list.map((p) => p.f).filter(isFinite), ys = list.map((p) => p.y).filter(isFinite);
    const fmax = Math.max(1, Math.ceil(Math.max(0, ...fs)));
    let ylo = Math.min(...ys), yhi = Math.max(...ys);
    if (!isFinite(ylo)) { ylo = -1; yhi = 1; }
    if (yhi - ylo < 2) { const m = (yhi + ylo) / 2; ylo = m - 1; yhi = m + 1; }
    const X = (t) => L + (W - L - R) * (t - t0) / TRACE_S;
    const YF = (f) => H - B - (H - B - T) * f / fmax;
    const YY = (y) => H - B - (H - B - T) * (y - ylo) / (yhi - ylo);
    tctx.strokeStyle = '#333a47';
    tctx.lineWidth = 1;
    for (let k = 0; k <= 4; k++) {
      const y = T + (H - B - T) * k / 4;
      tctx.beginPath(); tctx.moveTo(L, y); tctx.lineTo(W - R, y); tctx.stroke();
    }
    const line = (key, Yf, color) => {
      tctx.strokeStyle = color; tctx.lineWidth = 1.6; tctx.beginPath();
      let pen = false;
      for (const p of list) {
        if (p.t < t0 || !isFinite(p[key])) { pen = false; continue; }
        if (pen) tctx.lineTo(X(p.t), Yf(p[key])); else tctx.moveTo(X(p.t), Yf(p[key]));
        pen = true;
      }
      tctx.stroke();
    };
    line('y', YY, '#5ec8ff');
    line('f', YF, '#ffb454');
    tctx.fillStyle = '#ffb454'; tctx.textAlign = 'right';
    tctx.fillText(`${fmax} N`, L - 4, T + 4); tctx.fillText('0', L - 4, H - B + 3);
    tctx.fillStyle = '#5ec8ff'; tctx.textAlign = 'left';
    tctx.fillText(`${fmt(yhi, 1)}`, W - R + 4, T + 4); tctx.fillText(`${fmt(ylo, 1)}`, W - R + 4, H - B + 3);
    tctx.fillStyle = '#c9ceda'; tctx.textAlign = 'center';
    tctx.fillText(`last ${TRACE_S} s (t = ${fmt(t1, 2)} s)`, (L + W - R) / 2, H - 4);
    tctx.textAlign = 'left';
    tctx.fillStyle = '#ffb454'; tctx.fillText('|f| (N)', L + 4, 11);
    tctx.fillStyle = '#5ec8ff'; tctx.fillText('lead height y (cm)', L + 56, 11);
  };

  // ---- render loop -------------------------------------------------------------------------
  let tick = null; // per-frame hook (replay playback)
  const animate = (now) => {
    if (tick) tick(now);
    placeCamera();
    if (renderer) renderer.render(scene, camera);
    requestAnimationFrame(animate);
  };

  // ---- camera controls (both modes): right-drag / arrows orbit, +/- zoom, V resets ---------
  let rightDrag = null;
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('pointerdown', (e) => {
    if (e.button === 2) { rightDrag = { x: e.clientX, y: e.clientY }; canvas.setPointerCapture(e.pointerId); }
  });
  canvas.addEventListener('pointerup', (e) => { if (e.button === 2) rightDrag = null; });
  const orbitBy = (daz, del) => {
    orbit.az += daz;
    orbit.el = clamp(orbit.el + del, -0.2, 1.45);
  };
  const onKeyCamera = (e) => {
    const k = e.key;
    if (k === 'ArrowLeft') orbitBy(-0.06, 0);
    else if (k === 'ArrowRight') orbitBy(0.06, 0);
    else if (k === 'ArrowUp') orbitBy(0, 0.05);
    else if (k === 'ArrowDown') orbitBy(0, -0.05);
    else if (k === '+' || k === '=') orbit.radius = Math.max(10, orbit.radius / 1.1);
    else if (k === '-' || k === '_') orbit.radius = Math.min(400, orbit.radius * 1.1);
    else if (k === 'v' || k === 'V') { orbit.az = 0.35; orbit.el = 0.42; orbit.framed = false; shownScene = null; if (api.lastSnapshot) updateEnvironment(api.lastSnapshot.scene); }
    else return false;
    e.preventDefault();
    return true;
  };

  if (mode === 'replay') startReplay(); else startLive();
  requestAnimationFrame(animate);

  // ================================ live =====================================================
  function startLive() {
    const hand = api.hand;
    let sending = false, pendingSend = false, lastSent = 0;
    const sendHand = () => {
      placeGhost();
      const now = performance.now();
      if (sending || now - lastSent < SEND_MS) {
        if (!pendingSend) { pendingSend = true; setTimeout(() => { pendingSend = false; sendHand(); }, SEND_MS); }
        return Promise.resolve(null);
      }
      sending = true; lastSent = now;
      return fetch('./hand', {
        method: 'POST', headers: { 'Content-Type': 'application/json' },
        body: JSON.stringify({ centre: hand.centre, axis: hand.axis, engaged: hand.engaged }),
      }).then((r) => r.json()).then((s) => { if (s && !s.error) showSnapshot(s); else if (s) message(s.error); return s; })
        .catch((err) => { message(`cannot reach the viewer server (${err.message})`); return null; })
        .finally(() => { sending = false; });
    };
    const clampHand = () => {
      for (let i = 0; i < 3; i++) hand.centre[i] = clamp(hand.centre[i], HOME[i] - WORKSPACE[i], HOME[i] + WORKSPACE[i]);
    };
    const showEngaged = () => {
      const el = $('engaged');
      el.textContent = hand.engaged ? 'grabbed — click to release' : 'released — click to grab';
      el.classList.toggle('on', hand.engaged);
    };
    // tilt: axis = normalize(tan ax, 1, tan az)
    const tilt = { x: 0, z: 0 };
    const setAxisFromTilt = () => {
      const a = [Math.tan(tilt.x), 1, Math.tan(tilt.z)], n = norm(a);
      hand.axis = [a[0] / n, a[1] / n, a[2] / n];
    };
    // the lead tip follows the cursor on the horizontal plane through its target height
    let lastMouse = null;
    const raycaster = new THREE.Raycaster();
    const fromMouse = () => {
      if (!lastMouse) return false;
      const r = canvas.getBoundingClientRect();
      const ndc = new THREE.Vector2(((lastMouse.x - r.left) / r.width) * 2 - 1, -((lastMouse.y - r.top) / r.height) * 2 + 1);
      placeCamera();
      raycaster.setFromCamera(ndc, camera);
      const a = hand.axis, c = hand.centre;
      const plane = new THREE.Plane(new THREE.Vector3(0, 1, 0), -(c[1] - HALF * a[1]));
      const p = new THREE.Vector3();
      if (Math.abs(raycaster.ray.direction.y) < 0.05 || !raycaster.ray.intersectPlane(plane, p)) return false;
      hand.centre[0] = p.x + HALF * a[0];
      hand.centre[2] = p.z + HALF * a[2];
      clampHand();
      return true;
    };
    const moveVertical = (dy) => {
      hand.centre[1] += dy;
      clampHand();
      fromMouse();
      sendHand();
    };

    let downAt = null;
    canvas.addEventListener('pointerdown', (e) => { if (e.button === 0) downAt = { x: e.clientX, y: e.clientY }; });
    canvas.addEventListener('pointerup', (e) => {
      if (e.button === 0 && downAt && Math.hypot(e.clientX - downAt.x, e.clientY - downAt.y) < 6) {
        hand.engaged = !hand.engaged;
        showEngaged();
        sendHand();
      }
      downAt = null;
    });
    canvas.addEventListener('pointermove', (e) => {
      if (rightDrag) {
        orbitBy(-(e.clientX - rightDrag.x) * 0.008, (e.clientY - rightDrag.y) * 0.006);
        rightDrag = { x: e.clientX, y: e.clientY };
        return;
      }
      if (e.shiftKey) {
        const dx = lastMouse ? e.clientX - lastMouse.x : 0, dy = lastMouse ? e.clientY - lastMouse.y : 0;
        tilt.x = clamp(tilt.x - dx * 0.006, -MAX_TILT, MAX_TILT);
        tilt.z = clamp(tilt.z - dy * 0.006, -MAX_TILT, MAX_TILT);
        setAxisFromTilt();
        lastMouse = { x: e.clientX, y: e.clientY };
        sendHand();
        return;
      }
      lastMouse = { x: e.clientX, y: e.clientY };
      if (fromMouse()) sendHand();
    });
    canvas.addEventListener('wheel', (e) => {
      e.preventDefault();
      moveVertical(-clamp(e.deltaY, -300, 300) * 0.01);
    }, { passive: false });
    window.addEventListener('keydown', (e) => {
      if (onKeyCamera(e)) return;
      if (e.key === 'w' || e.key === 'W') moveVertical(0.25);
      else if (e.key === 's' || e.key === 'S') moveVertical(-0.25);
      else if (e.key === 'e' || e.key === 'E') { hand.engaged = !hand.engaged; showEngaged(); sendHand(); }
    });
    const doReset = () => fetch('./reset', { method: 'POST' }).then((r) => r.json()).then((s) => {
      hand.centre = HOME.slice(); hand.axis = [0, 1, 0]; hand.engaged = false; tilt.x = tilt.z = 0;
      samples = []; showEngaged(); placeGhost(); showSnapshot(s); message(''); return s;
    });
    $('reset').addEventListener('click', (e) => { e.stopPropagation(); doReset(); });

    api.setHand = (centre, axis, engaged) => {
      if (!isVec(centre)) throw new TypeError('setHand: centre must be [x, y, z] (cm)');
      hand.centre = centre.slice();
      clampHand();
      if (isVec(axis) && norm(axis) > 1e-9) { const n = norm(axis); hand.axis = axis.map((x) => x / n); }
      if (typeof engaged === 'boolean') hand.engaged = engaged;
      showEngaged();
      sending = false; lastSent = 0; // send now
      return sendHand();
    };
    api.reset = doReset;

    const poll = () => {
      fetch('./state', { cache: 'no-store' }).then((r) => r.json()).then((s) => {
        showSnapshot(s);
        const p = sampleOf(s);
        if (samples.length && p.t < samples[samples.length - 1].t) samples = []; // reset elsewhere
        samples.push(p);
        while (samples.length && samples[0].t < p.t - TRACE_S - 0.5) samples.shift();
        drawTrace(samples);
        api.ready = true;
        setTimeout(poll, POLL_MS);
      }).catch((err) => {
        message(`cannot reach the viewer server (${err.message}); retrying`);
        setTimeout(poll, 500);
      });
    };
    showEngaged();
    placeGhost();
    poll();
  }

  // ================================ replay ===================================================
  function startReplay() {
    for (const el of document.querySelectorAll('.live-only')) el.hidden = true;
    $('help').textContent = 'space: play/pause · slider: scrub · right-drag or arrow keys: orbit · +/−: zoom · V: reset view';
    const rec = opts.record || {};
    const frames = Array.isArray(rec.frames) ? rec.frames : [];
    api.frameCount = frames.length;
    $('env').textContent = rec.env || 'recording';
    if (!frames.length) { message('this recording has no frames'); return; }
    // a frame without "scene" shows the last one before it (a recorder may store the scene only on change)
    let lastScene;
    const sceneOf = frames.map((f) => (f && f.scene !== undefined ? (lastScene = f.scene) : lastScene));
    const times = frames.map((f, i) => (typeof f.t === 'number' ? f.t : i * (rec.frame_dt || 0.01)));
    const allSamples = frames.map((f, i) => ({ ...sampleOf(f), t: times[i] }));
    const T0 = times[0], T1 = times[times.length - 1];
    const scrub = $('scrub'), play = $('play'), speed = $('speed');
    $('replay').hidden = false;
    scrub.max = String(frames.length - 1);
    let playing = true, tPlay = T0, lastNow = null, index = -1;
    const indexAt = (t) => { // last frame with time <= t
      let lo = 0, hi = times.length - 1;
      while (lo < hi) { const m = (lo + hi + 1) >> 1; if (times[m] <= t) lo = m; else hi = m - 1; }
      return lo;
    };
    const show = (i) => {
      i = clamp(i | 0, 0, frames.length - 1);
      if (i === index) return;
      index = i;
      showSnapshot({ env: rec.env, ...frames[i], t: times[i], scene: sceneOf[i] });
      scrub.value = String(i);
      $('frame').textContent = `frame ${i + 1}/${frames.length} · ${fmt(times[i], 2)}/${fmt(T1, 2)} s`;
      const t = times[i];
      let j0 = indexAt(t - TRACE_S);
      const win = allSamples.slice(j0, i + 1);
      const step = Math.max(1, Math.ceil(win.length / 800));
      drawTrace(step === 1 ? win : win.filter((_, k) => k % step === 0 || k === win.length - 1));
    };
    const setPlaying = (on) => { playing = on; play.textContent = on ? 'Pause' : 'Play'; lastNow = null; };
    play.addEventListener('click', () => {
      if (!playing && index >= frames.length - 1) tPlay = T0;
      setPlaying(!playing);
    });
    scrub.addEventListener('input', () => { const i = Number(scrub.value); tPlay = times[i]; show(i); });
    window.addEventListener('keydown', (e) => {
      if (onKeyCamera(e)) return;
      if (e.key === ' ') { e.preventDefault(); play.click(); }
    });
    tick = (now) => {
      if (playing) {
        if (lastNow !== null) tPlay += ((now - lastNow) / 1000) * Number(speed.value);
        lastNow = now;
        if (tPlay >= T1) { tPlay = T1; setPlaying(false); }
      }
      show(indexAt(tPlay));
    };
    api.seek = (i) => { setPlaying(false); i = clamp(i | 0, 0, frames.length - 1); tPlay = times[i]; show(i); return api.lastSnapshot; };
    api.play = () => setPlaying(true);
    api.pause = () => setPlaying(false);
    api.setHand = () => false; // a replay has no hand
    show(0);
    api.ready = true;
  }
}
