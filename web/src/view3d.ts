// The 3D view (three.js): a low-poly aircraft sized from the profile (span, chord,
// fuselage and tail from bridge/web/scene.py) at its attitude, over a ground plane
// with the runway and the waypoints, the flown path as a ribbon; chase and orbit cameras.
// Frames: the page's north/east/up [m] of home map to three.js x = east, y = up, z = -north.
import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import type { Frame, Scene, TrailPoint } from "./logic";

const GROUND_SIZE_M = 40000;
const RIBBON_EVERY_S = 0.5; // rebuild the path ribbon at most this often [s of wall time]

/** three.js position of north, east [m] and height above home [m]. */
function pos(n: number, e: number, up: number): THREE.Vector3 {
  return new THREE.Vector3(e, up, -n);
}

/** A box given in body axes (x forward, y right, z down) [m] at a body-axes centre. */
function bodyBox(lx: number, ly: number, lz: number, cx: number, cy: number, cz: number, color: number): THREE.Mesh {
  const mesh = new THREE.Mesh(new THREE.BoxGeometry(ly, lz, lx), new THREE.MeshLambertMaterial({ color }));
  mesh.position.set(cy, -cz, -cx);
  return mesh;
}

export class View3D {
  renderer: THREE.WebGLRenderer;
  scene = new THREE.Scene();
  camera = new THREE.PerspectiveCamera(55, 1, 0.5, 60000);
  aircraft = new THREE.Group();
  world = new THREE.Group();
  ribbon: THREE.Mesh | null = null;
  controls: OrbitControls;
  mode: "chase" | "orbit" = "chase";
  lastRibbon = 0;
  span = 11;

  constructor(public host: HTMLElement) {
    this.renderer = new THREE.WebGLRenderer({ antialias: false, powerPreference: "low-power" });
    host.appendChild(this.renderer.domElement);
    this.scene.background = new THREE.Color(0x9cc3e6);
    this.scene.fog = new THREE.Fog(0x9cc3e6, 3000, 20000);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x556644, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(3000, 6000, 2000);
    this.scene.add(sun, this.aircraft, this.world);
    const ground = new THREE.Mesh(new THREE.PlaneGeometry(GROUND_SIZE_M, GROUND_SIZE_M),
      new THREE.MeshLambertMaterial({ color: 0x6f8f4e }));
    ground.rotation.x = -Math.PI / 2;
    this.scene.add(ground);
    const grid = new THREE.GridHelper(GROUND_SIZE_M, 40, 0x4f6b36, 0x5d7a42);
    grid.position.y = 0.05;
    this.scene.add(grid);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.enabled = false;
    this.camera.position.set(-60, 30, 60);
  }

  setCamera(mode: "chase" | "orbit"): void {
    this.mode = mode;
    this.controls.enabled = mode === "orbit";
    if (mode === "orbit") {
      const a = this.aircraft.position;
      this.camera.position.set(a.x + 2.5 * this.span, a.y + 1.2 * this.span, a.z + 2.5 * this.span);
      this.controls.target.copy(a);
    }
  }

  setScene(s: Scene): void {
    this.world.clear();
    this.aircraft.clear();
    const a = s.aircraft;
    this.span = a.span_m;
    const L = a.length_m, c = a.chord_m, fus = 0.11 * L;
    // high wing, fuselage, tailplane, fin (body axes, the centre of gravity at the origin)
    this.aircraft.add(bodyBox(L, fus, fus * 1.2, 0.05 * L, 0, 0, 0xf2f2f2));
    this.aircraft.add(bodyBox(c, a.span_m, 0.12, 0, 0, -0.65 * fus, 0xe8e8e8));
    this.aircraft.add(bodyBox(0.75 * c, a.tail_span_m, 0.08, -0.5 * L, 0, -0.2 * fus, 0xe8e8e8));
    this.aircraft.add(bodyBox(0.9 * c, 0.08, 0.16 * L, -0.48 * L, 0, -0.8 * fus, 0xc03030));
    this.aircraft.add(bodyBox(0.05, 0.3 * a.span_m * 0.25, 0.05, 0.55 * L, 0, 0, 0x333333)); // propeller
    const r = s.runway, hd = (r.heading_deg * Math.PI) / 180;
    const runway = new THREE.Mesh(new THREE.PlaneGeometry(r.width_m, r.length_m),
      new THREE.MeshLambertMaterial({ color: 0x4a4f57 }));
    runway.rotation.x = -Math.PI / 2;
    runway.rotation.z = -hd; // the runway's length along its heading (clockwise from north)
    const mid = r.length_m / 2 - r.behind_home_m;
    runway.position.copy(pos(mid * Math.cos(hd), mid * Math.sin(hd), 0.1));
    this.world.add(runway);
    for (const it of s.items) {
      if (!it.positioned) continue;
      const post = new THREE.Mesh(new THREE.CylinderGeometry(1.5, 1.5, Math.max(it.alt_m, 1), 8),
        new THREE.MeshLambertMaterial({ color: 0x5fa8ff, transparent: true, opacity: 0.6 }));
      post.position.copy(pos(it.north_m, it.east_m, Math.max(it.alt_m, 1) / 2));
      const ball = new THREE.Mesh(new THREE.SphereGeometry(6, 12, 8), new THREE.MeshLambertMaterial({ color: 0x5fa8ff }));
      ball.position.copy(pos(it.north_m, it.east_m, it.alt_m));
      this.world.add(post, ball);
      if (it.loiter_radius_m !== null) {
        const ring = new THREE.Mesh(new THREE.TorusGeometry(it.loiter_radius_m, 1.5, 6, 96),
          new THREE.MeshBasicMaterial({ color: 0x5fa8ff }));
        ring.rotation.x = Math.PI / 2;
        ring.position.copy(pos(it.north_m, it.east_m, it.alt_m));
        this.world.add(ring);
      }
    }
  }

  update(f: Frame, trail: TrailPoint[]): void {
    this.aircraft.position.copy(pos(f.north_m, f.east_m, f.alt_m));
    // attitude: yaw (heading, clockwise seen from above), pitch (nose up), roll (right wing down)
    const d = Math.PI / 180;
    this.aircraft.rotation.set(f.pitch_deg * d, -f.heading_deg * d, -f.roll_deg * d, "YXZ");
    const now = performance.now() / 1000;
    if (now - this.lastRibbon > RIBBON_EVERY_S) {
      this.lastRibbon = now;
      this.buildRibbon(trail);
    }
  }

  buildRibbon(trail: TrailPoint[]): void {
    if (this.ribbon !== null) {
      this.scene.remove(this.ribbon);
      this.ribbon.geometry.dispose();
    }
    if (trail.length < 2) return;
    const step = Math.max(1, Math.floor(trail.length / 1500));
    const verts: number[] = [];
    const index: number[] = [];
    let k = 0;
    for (let i = 0; i < trail.length; i += step) {
      const p = trail[i];
      const top = pos(p[1], p[2], p[3]), bottom = pos(p[1], p[2], Math.max(0, p[3] - 4));
      verts.push(top.x, top.y, top.z, bottom.x, bottom.y, bottom.z);
      if (k > 0) index.push(2 * k - 2, 2 * k - 1, 2 * k, 2 * k - 1, 2 * k + 1, 2 * k);
      k++;
    }
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.Float32BufferAttribute(verts, 3));
    geometry.setIndex(index);
    this.ribbon = new THREE.Mesh(geometry, new THREE.MeshBasicMaterial({
      color: 0xffb347, side: THREE.DoubleSide, transparent: true, opacity: 0.75,
    }));
    this.scene.add(this.ribbon);
  }

  render(): void {
    const w = this.host.clientWidth, h = this.host.clientHeight;
    const size = this.renderer.getSize(new THREE.Vector2());
    if (size.x !== w || size.y !== h) {
      this.renderer.setSize(w, h, true);
      this.camera.aspect = w / Math.max(h, 1);
      this.camera.updateProjectionMatrix();
    }
    const a = this.aircraft;
    if (this.mode === "chase") {
      const back = new THREE.Vector3(0, 0.35 * this.span, 2.2 * this.span);
      back.applyEuler(new THREE.Euler(0, a.rotation.y, 0));
      this.camera.position.copy(a.position).add(back);
      this.camera.lookAt(a.position);
    } else { // the camera keeps its offset from the aircraft; the user turns it about it
      this.camera.position.add(a.position.clone().sub(this.controls.target));
      this.controls.target.copy(a.position);
      this.controls.update();
    }
    this.renderer.render(this.scene, this.camera);
  }
}
