// The 3D view of the operator page: each bone as a segment from its parent's rotation centre to
// its own, with its x/y/z axes in the anatomy's frame (world = the anatomy's coordinates), the
// rest pose as a grey ghost, orbit and zoom (OrbitControls), stale / clamped / faulted bones in
// their colour with a label. three.js is Debian's libjs-three, served under /three/.
import * as THREE from "/three/build/three.module.js";
import {OrbitControls} from "/three/examples/jsm/controls/OrbitControls.js";

const COLOURS = {fresh: 0x7fc8ff, stale: 0xf0b429, clamped: 0xd66bff, faulted: 0xff4d4f};
const FLAG_STALE = 1, FLAG_CLAMPED = 2, FLAG_FAULTED = 4;

function stateOf(flags) {
  if (flags & FLAG_FAULTED) return "faulted";
  if (flags & FLAG_STALE) return "stale";
  if (flags & FLAG_CLAMPED) return "clamped";
  return "fresh";
}

export class View3D {
  constructor(container, meta) {
    const probe = document.createElement("canvas");
    if (!(probe.getContext("webgl2") || probe.getContext("webgl"))) throw new Error("WebGL is not available");
    this.container = container;
    this.meta = meta;
    this.renderer = new THREE.WebGLRenderer({antialias: true, preserveDrawingBuffer: true});
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.renderer.setClearColor(0x0d0f12);
    container.append(this.renderer.domElement);
    this.scene = new THREE.Scene();

    // The anatomy's extent: its longest axis is up (a standing patient's height).
    const rest = meta.bones.map((b) => new THREE.Vector3(...b.rest_position));
    const box = new THREE.Box3().setFromPoints(rest);
    const size = box.getSize(new THREE.Vector3());
    const centre = box.getCenter(new THREE.Vector3());
    const up = size.x >= size.y && size.x >= size.z ? new THREE.Vector3(1, 0, 0)
             : size.y >= size.z ? new THREE.Vector3(0, 1, 0) : new THREE.Vector3(0, 0, 1);
    const height = Math.max(size.x, size.y, size.z) || 1;
    this.axisLength = height * 0.06;
    this.camera = new THREE.PerspectiveCamera(40, 1, height * 0.01, height * 100);
    this.camera.up.copy(up);
    // Look from the side of the shortest horizontal extent (the patient's front or back).
    const side = [new THREE.Vector3(1, 0, 0), new THREE.Vector3(0, 1, 0), new THREE.Vector3(0, 0, 1)]
      .filter((a) => a.dot(up) === 0)
      .sort((a, b) => a.dot(size) - b.dot(size))[0];
    this.camera.position.copy(centre).addScaledVector(side, -height * 1.8).addScaledVector(up, height * 0.1);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.copy(centre);
    this.controls.update();
    this.controls.addEventListener("change", () => this.invalidate());

    this.scene.add(new THREE.AmbientLight(0xffffff, 1));
    const grid = new THREE.GridHelper(height * 1.5, 15, 0x334155, 0x1f2937);
    grid.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), up);
    grid.position.copy(centre).addScaledVector(up, -size.dot(up) / 2);
    this.scene.add(grid);

    this.parentIndex = meta.bones.map((b) => meta.bones.findIndex((p) => p.name === b.parent));
    this.ghost = this.skeleton(0x5b6472, 0.45);
    this.live = this.skeleton(COLOURS.fresh, 1);
    this.pose(this.ghost, meta.bones.map((b) => [...b.rest_position, ...b.rest_orientation]));
    this.live.group.visible = false;

    // Labels of the flagged bones, outside the canvas (DOM, over it).
    this.labels = meta.bones.map((b) => {
      const l = document.createElement("div");
      l.className = "label3d";
      l.dataset.labelBone = b.name;
      l.hidden = true;
      container.append(l);
      return l;
    });
    this.resize();
    new ResizeObserver(() => this.resize()).observe(container);
  }

  // One skeleton: a segment per bone with a parent, an axes triad per bone.
  skeleton(colour, opacity) {
    const group = new THREE.Group();
    const n = this.meta.bones.length;
    const positions = new Float32Array(n * 6);
    const geo = new THREE.BufferGeometry();
    geo.setAttribute("position", new THREE.BufferAttribute(positions, 3));
    const colours = new Float32Array(n * 6);
    geo.setAttribute("color", new THREE.BufferAttribute(colours, 3));
    const lines = new THREE.LineSegments(geo, new THREE.LineBasicMaterial({
      vertexColors: true, transparent: opacity < 1, opacity}));
    group.add(lines);
    const c = new THREE.Color(colour);
    for (let i = 0; i < n * 2; i++) c.toArray(colours, i * 3);
    const axes = [], joints = [];
    const jointGeo = new THREE.SphereBufferGeometry(this.axisLength * 0.18, 10, 8);
    for (let i = 0; i < n; i++) {
      const a = new THREE.AxesHelper(this.axisLength);
      if (opacity < 1) { a.material.transparent = true; a.material.opacity = opacity * 0.6; }
      group.add(a);
      axes.push(a);
      const j = new THREE.Mesh(jointGeo, new THREE.MeshBasicMaterial({color: colour, transparent: opacity < 1, opacity}));
      group.add(j);
      joints.push(j);
    }
    this.scene.add(group);
    return {group, lines, positions, colours, axes, joints};
  }

  // bones[i] = [px, py, pz, qw, qx, qy, qz, flags?]
  pose(sk, bones) {
    bones.forEach((b, i) => {
      const p = this.parentIndex[i];
      const from = p >= 0 ? bones[p] : b;
      sk.positions.set([from[0], from[1], from[2], b[0], b[1], b[2]], i * 6);
      sk.axes[i].position.set(b[0], b[1], b[2]);
      sk.axes[i].quaternion.set(b[4], b[5], b[6], b[3]);
      sk.joints[i].position.set(b[0], b[1], b[2]);
    });
    sk.lines.geometry.attributes.position.needsUpdate = true;
    sk.lines.geometry.computeBoundingSphere();
  }

  update(s) {
    this.live.group.visible = true;
    this.pose(this.live, s.bones);
    const c = new THREE.Color();
    s.bones.forEach((b, i) => {
      const state = stateOf(b[7]);
      c.setHex(COLOURS[state]);
      c.toArray(this.live.colours, i * 6);
      c.toArray(this.live.colours, i * 6 + 3);
      this.live.joints[i].material.color.copy(c);
      const label = this.labels[i];
      label.hidden = state === "fresh";
      if (!label.hidden) {
        label.textContent = `${this.meta.bones[i].name}: ${state}`;
        label.style.color = `#${c.getHexString()}`;
      }
    });
    this.live.lines.geometry.attributes.color.needsUpdate = true;
    this.invalidate();
  }

  // Draws at the next animation frame, once however many updates came in before it.
  invalidate() {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      this.render();
    });
  }

  resize() {
    const w = this.container.clientWidth, h = this.container.clientHeight;
    this.renderer.setSize(w, h);
    this.camera.aspect = w / Math.max(h, 1);
    this.camera.updateProjectionMatrix();
    this.invalidate();
  }

  render() {
    this.renderer.render(this.scene, this.camera);
    const w = this.container.clientWidth, h = this.container.clientHeight;
    const v = new THREE.Vector3();
    this.labels.forEach((l, i) => {
      if (l.hidden) return;
      v.copy(this.live.joints[i].position).project(this.camera);
      l.style.left = `${((v.x + 1) / 2) * w}px`;
      l.style.top = `${((1 - v.y) / 2) * h}px`;
    });
  }
}
