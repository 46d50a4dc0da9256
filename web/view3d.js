// The duct (its wall mesh, as imaged, semi-transparent) and the chain (one cylinder per link,
// coloured by its contact force from green through yellow to red at the warning threshold) in a
// three.js scene the user turns with the mouse (OrbitControls). Coordinates are LPS mm.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

// Most redraws a second: with a GPU, and with a software renderer (SwiftShader, a headless
// browser), whose drawing takes the page's main thread from the head camera's frames.
const MAX_FPS = 20;
const MAX_FPS_SOFTWARE = 3;

function isSoftware(renderer) {
  const gl = renderer.getContext();
  const ext = gl.getExtension('WEBGL_debug_renderer_info');
  const name = ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
  return /swiftshader|llvmpipe|software/i.test(String(name));
}

export class DuctView {
  constructor(container, enabled = true) {
    this.container = container;
    this.links = [];
    this.info = null;
    this.renderer = null;
    if (!enabled) {
      container.textContent = 'The 3D view is off (?view3d=0).';
      return;
    }
    try {
      this.renderer = new THREE.WebGLRenderer({ antialias: false });
    } catch (e) {
      container.textContent = 'This browser has no WebGL: the 3D view is off (the rest of the page works).';
      this.renderer = null;
      return;
    }
    this.software = isSoftware(this.renderer);
    this.maxFps = this.software ? MAX_FPS_SOFTWARE : MAX_FPS;
    if (this.software) this.renderer.setPixelRatio(0.5);
    this.renderer.setSize(container.clientWidth, container.clientHeight);
    // With a software renderer the page shows a 2D copy of each drawing: the browser's compositor
    // would otherwise read the WebGL canvas back at every repaint of the page (every camera frame).
    this.shown = this.renderer.domElement;
    if (this.software) {
      this.shown = document.createElement('canvas');
      this.shown.style.width = '100%';
      this.shown.style.height = '100%';
      this.copy = this.shown.getContext('2d');
    }
    container.appendChild(this.shown);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x1b1f24);
    this.camera = new THREE.PerspectiveCamera(45, container.clientWidth / container.clientHeight, 0.5, 5000);
    this.camera.up.set(0, 0, 1);  // LPS: superior up
    this.controls = new OrbitControls(this.camera, this.shown);
    this.scene.add(new THREE.AmbientLight(0xffffff, 0.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.2);
    sun.position.set(-1, -2, 3);
    this.scene.add(sun);
    this.chain = new THREE.Group();
    this.scene.add(this.chain);
    this.cylinder = new THREE.CylinderGeometry(1, 1, 1, 16);
    new ResizeObserver(() => this.resize()).observe(container);
    // Drawn on demand (a new state, the user turning the view), at most maxFps times a second.
    this.lastDraw = 0;
    this.scheduled = false;
    this.controls.addEventListener('change', () => this.invalidate());
    this.invalidate();
  }

  // Schedules one redraw, no sooner than 1 / maxFps after the last one; nothing runs while the
  // view stands still.
  invalidate() {
    if (!this.renderer || this.scheduled) return;
    this.scheduled = true;
    const wait = Math.max(0, 1000 / this.maxFps - (performance.now() - this.lastDraw));
    setTimeout(() => requestAnimationFrame(() => {
      this.scheduled = false;
      this.lastDraw = performance.now();
      this.renderer.render(this.scene, this.camera);
      if (this.copy) {
        const from = this.renderer.domElement;
        if (this.shown.width !== from.width || this.shown.height !== from.height) {
          this.shown.width = from.width;
          this.shown.height = from.height;
        }
        this.copy.drawImage(from, 0, 0);
      }
    }), wait);
  }

  resize() {
    if (!this.renderer) return;
    const w = this.container.clientWidth, h = this.container.clientHeight;
    this.renderer.setSize(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.invalidate();
  }

  setInfo(info) {
    this.info = info;
    if (!this.renderer || !info.target_mm) return;
    const target = new THREE.Mesh(new THREE.SphereGeometry(info.target_radius_mm, 16, 12),
      new THREE.MeshBasicMaterial({ color: 0x3498db, wireframe: true }));
    target.position.fromArray(info.target_mm);
    this.scene.add(target);
  }

  // mesh.bin: "EPM1", uint32 V, uint32 T, V x 3 float32, T x 3 uint32 (stages/navigate/mesh_message.hpp).
  setMesh(buffer) {
    if (!this.renderer) return;
    const view = new DataView(buffer);
    const nv = view.getUint32(4, true), nt = view.getUint32(8, true);
    const positions = new Float32Array(buffer, 12, nv * 3);
    const indices = new Uint32Array(buffer, 12 + nv * 12, nt * 3);
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(positions, 3));
    geometry.setIndex(new THREE.BufferAttribute(indices, 1));
    geometry.computeVertexNormals();
    geometry.computeBoundingSphere();
    const wall = new THREE.Mesh(geometry, new THREE.MeshLambertMaterial({
      color: 0xe8a090, transparent: true, opacity: 0.25, side: THREE.DoubleSide, depthWrite: false }));
    this.scene.add(wall);
    const s = geometry.boundingSphere;
    this.controls.target.copy(s.center);
    this.camera.position.copy(s.center).add(new THREE.Vector3(0, -2.2 * s.radius, 0.6 * s.radius));
    this.camera.far = 10 * s.radius;
    this.camera.updateProjectionMatrix();
    this.controls.update();
    this.invalidate();
  }

  colour(forceN) {
    const threshold = this.info ? this.info.warn_force_N : 0.05;
    const u = Math.min(Math.max(forceN / threshold, 0), 1);
    return new THREE.Color().setHSL(0.33 * (1 - u), 0.85, 0.5);
  }

  // links: [[px, py, pz, dx, dy, dz, force_N], ...] (the state message).
  update(state) {
    if (!this.renderer) return;
    const radius = this.info ? this.info.link_diameter_mm / 2 : 1.5;
    while (this.links.length < state.links.length) {
      const m = new THREE.Mesh(this.cylinder, new THREE.MeshLambertMaterial({ color: 0x2ecc71 }));
      this.chain.add(m);
      this.links.push(m);
    }
    const up = new THREE.Vector3(0, 1, 0);
    state.links.forEach((l, i) => {
      const p = new THREE.Vector3(l[0], l[1], l[2]), d = new THREE.Vector3(l[3], l[4], l[5]);
      const axis = d.clone().sub(p);
      const length = Math.max(axis.length(), 1e-6);
      const m = this.links[i];
      m.position.copy(p).add(d).multiplyScalar(0.5);
      m.quaternion.setFromUnitVectors(up, axis.normalize());
      m.scale.set(radius, length, radius);
      m.material.color.copy(this.colour(l[6] ?? 0));
    });
    this.invalidate();
  }
}
