// The page: one WebSocket to the simulator (or the tlog playback), the readouts
// (data-telemetry="KEY": the frame's keys, bridge/web/frame.py; data-value holds the
// raw number), the 2D map, the instruments and the 3D view, drawn once per animation
// frame from the latest state; the controls only when the server allows them.
import { type Frame, type Scene, Trail, type TrailPoint, clock, fmt, windFrom } from "./logic";
import { drawInstruments } from "./instruments";
import { MapView } from "./view2d";
import { View3D } from "./view3d";

interface Hello { controls: boolean; playback: boolean; modes: string[]; faults: string[]; duration_s?: number }

const params = new URLSearchParams(location.search);
const trail = new Trail(Number(params.get("trail_s") ?? 300));
const map = new MapView(document.getElementById("map") as HTMLCanvasElement, params.get("tiles"));
const adi = document.getElementById("adi") as HTMLCanvasElement;
let view3d: View3D | null = null;
try {
  if (params.get("3d") !== "off") view3d = new View3D(document.getElementById("view3d")!); // ?3d=off: no 3D
} catch (error) {
  document.getElementById("view3d")!.textContent = "3D view: WebGL is not available in this browser";
  console.warn("3D view off:", error);
}
let scene: Scene | null = null;
let frame: Frame | null = null;
let socket: WebSocket | null = null;
let hello: Hello | null = null;
let seeking = false;

const DECIMALS: Record<string, number> = { t_s: 1, heading_deg: 0, course_deg: 0, current: 0, dist_to_go_m: 0, north_m: 0, east_m: 0 };

function setReadout(key: string, value: unknown): void {
  for (const el of document.querySelectorAll<HTMLElement>(`[data-telemetry="${key}"]`)) {
    if (el instanceof HTMLMeterElement) { el.value = typeof value === "number" ? value : 0; }
    else if (typeof value === "number") el.textContent = key === "t_s" ? clock(value) : fmt(value, DECIMALS[key] ?? 1);
    else if (typeof value === "boolean") el.textContent = key === "armed" ? (value ? "ARMED" : "disarmed") : String(value);
    else el.textContent = value === null || value === undefined ? (key === "phase" ? "" : "--") : String(value);
    el.dataset.value = value === null || value === undefined ? "" : String(value);
  }
}

function send(command: Record<string, unknown>): void {
  if (socket !== null && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify(command));
}

function button(label: string, attrs: Record<string, string>, onClick: () => void, cls = ""): HTMLButtonElement {
  const b = document.createElement("button");
  b.textContent = label;
  for (const [k, v] of Object.entries(attrs)) b.setAttribute(k, v);
  if (cls) b.className = cls;
  b.addEventListener("click", onClick);
  return b;
}

function onHello(h: Hello): void {
  hello = h;
  const controls = document.getElementById("controls")!;
  controls.replaceChildren();
  controls.hidden = !h.controls;
  if (h.controls) {
    for (const m of h.modes) controls.append(button(m, { "data-mode": m }, () => send({ command: "mode", mode: m })));
    const faults = document.createElement("select");
    faults.setAttribute("data-control", "fault");
    for (const f of h.faults) faults.append(new Option(f, f));
    controls.append(faults, button("inject", { "data-control": "inject" }, () => send({ command: "fail", fault: faults.value }), "danger"));
    const wind = document.createElement("input");
    wind.placeholder = "wind 5@270";
    wind.size = 9;
    wind.setAttribute("data-control", "wind");
    controls.append(wind, button("set wind", { "data-control": "set-wind" }, () => {
      const [speed, from] = wind.value.split("@").map(Number);
      send({ command: "wind", speed_mps: speed, from_deg: from });
    }));
  }
  const playback = document.getElementById("playback")!;
  playback.hidden = !h.playback;
  if (h.playback) {
    const seek = playback.querySelector<HTMLInputElement>('[data-control="seek"]')!;
    seek.max = String(h.duration_s ?? 1);
    setReadout("duration_s", h.duration_s ?? null);
  }
}

let framesReceived = 0;

function onFrame(f: Frame): void {
  frame = f;
  framesReceived++;
  document.getElementById("status")!.dataset.frames = String(framesReceived);
  trail.add([f.t_s, f.north_m, f.east_m, f.alt_m]);
  for (const [k, v] of Object.entries(f)) if (k !== "type") setReadout(k, v);
  const wind = windFrom(f.wind_n_mps, f.wind_e_mps);
  setReadout("wind_speed_mps", wind.speed);
  setReadout("wind_from_deg", wind.speed > 0.05 ? wind.fromDeg : null);
  if (hello?.playback && !seeking) {
    document.querySelector<HTMLInputElement>('[data-control="seek"]')!.value = String(f.t_s);
  }
  for (const b of document.querySelectorAll<HTMLElement>("[data-mode]")) b.classList.toggle("active", b.dataset.mode === f.mode);
}

function logEvent(e: { t_s: number; source: string; message: string }): void {
  const list = document.getElementById("events")!;
  const li = document.createElement("li");
  li.textContent = `${clock(e.t_s)} ${e.source}: ${e.message}`;
  li.dataset.source = e.source;
  list.append(li);
  while (list.children.length > 200) list.firstElementChild!.remove();
  list.scrollTop = list.scrollHeight;
}

function onMessage(text: string): void {
  const m = JSON.parse(text);
  dirty = true;
  switch (m.type) {
    case "hello": onHello(m); break;
    case "scene": scene = m; map.view = null; view3d?.setScene(m); break;
    case "trail": trail.reset(m.points as TrailPoint[]); break;
    case "reset": trail.reset([]); document.getElementById("events")!.replaceChildren(); break;
    case "frame": onFrame(m); break;
    case "event": logEvent(m); break;
    case "ack":
      if (!m.ok) logEvent({ t_s: frame?.t_s ?? 0, source: "page", message: `${m.command}: ${m.error}` });
      break;
    case "playback": {
      const play = document.querySelector<HTMLButtonElement>('[data-control="play"]')!;
      play.textContent = m.playing ? "pause" : "play";
      play.dataset.playing = String(m.playing);
      break;
    }
  }
}

function connect(): void {
  const status = document.getElementById("status")!;
  const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`;
  socket = new WebSocket(url);
  socket.onopen = () => { status.textContent = "live"; status.dataset.status = "live"; };
  socket.onmessage = (e) => onMessage(e.data as string);
  socket.onclose = () => {
    status.textContent = "disconnected"; status.dataset.status = "closed";
    setTimeout(connect, 2000);
  };
}

const play = document.querySelector<HTMLButtonElement>('[data-control="play"]')!;
play.addEventListener("click", () => send({ command: play.dataset.playing === "true" ? "pause" : "play" }));
document.querySelector<HTMLSelectElement>('[data-control="speed"]')!.addEventListener("change", (e) =>
  send({ command: "speed", speed: Number((e.target as HTMLSelectElement).value) }));
const seek = document.querySelector<HTMLInputElement>('[data-control="seek"]')!;
seek.addEventListener("input", () => { seeking = true; });
seek.addEventListener("change", () => { seeking = false; send({ command: "seek", t_s: Number(seek.value) }); });
for (const b of document.querySelectorAll<HTMLButtonElement>("[data-camera]")) {
  b.addEventListener("click", () => {
    view3d?.setCamera(b.dataset.camera as "chase" | "orbit");
    for (const o of document.querySelectorAll("[data-camera]")) o.classList.toggle("active", o === b);
  });
}

// Drawn once per animation frame at most, and only when something changed (a frame
// from the server, a resize, a camera or zoom change): the page costs the machine
// little CPU (its frames come at 20 Hz; a software-rendered WebGL at 60 Hz would not).
let dirty = true;
const changed = (): void => { dirty = true; };
map.dirty = changed;
window.addEventListener("resize", changed);
for (const el of [document.getElementById("map")!, document.getElementById("view3d")!]) {
  for (const kind of ["wheel", "pointermove", "dblclick", "click"]) el.addEventListener(kind, changed);
}

function draw(): void {
  if (dirty) {
    dirty = false;
    map.draw(scene, trail, frame);
    drawInstruments(adi, frame);
    if (view3d !== null && frame !== null) view3d.update(frame, trail.points);
    view3d?.render();
  }
  requestAnimationFrame(draw);
}

connect();
requestAnimationFrame(draw);
