// The page's own logic, kept apart from drawing so that Vitest can test it:
// the view's metric transform, the scale bar, the trail, slippy-map tiles, formatting.

/** One live frame as the server sends it (bridge/web/frame.py: SI, the unit in every name). */
export interface Frame {
  t_s: number;
  lat_deg: number;
  lon_deg: number;
  alt_msl_m: number;
  alt_m: number;
  north_m: number;
  east_m: number;
  roll_deg: number;
  pitch_deg: number;
  heading_deg: number;
  course_deg: number;
  gs_mps: number;
  vs_mps: number;
  tas_mps: number;
  cas_mps: number | null;
  wind_n_mps: number;
  wind_e_mps: number;
  aileron: number;
  elevator: number;
  rudder: number;
  throttle: number;
  brake: number;
  mode?: string | null;
  armed?: boolean | null;
  current?: number | null;
  dist_to_go_m?: number | null;
  target_alt_m?: number | null;
  target_airspeed_mps?: number | null;
  phase?: string | null;
}

export interface Item {
  seq: number;
  command: string;
  positioned: boolean;
  north_m: number;
  east_m: number;
  alt_m: number;
  loiter_radius_m: number | null;
}

export interface Scene {
  source: string;
  home: { lat_deg: number; lon_deg: number; alt_msl_m: number };
  runway: { heading_deg: number; length_m: number; width_m: number; behind_home_m: number };
  items: Item[];
  loiter_radius_m: number;
  aircraft: { name: string; span_m: number; chord_m: number; length_m: number; tail_span_m: number };
}

/** [t_s, north_m, east_m, alt_m] */
export type TrailPoint = [number, number, number, number];

/** A view of the local metric frame: centre (north, east) [m] and scale [px per m]. */
export interface View {
  centerN: number;
  centerE: number;
  pxPerM: number;
  width: number;
  height: number;
}

/** Screen x, y [px] of a point north/east [m] of home (north up, east right). */
export function toScreen(v: View, north: number, east: number): [number, number] {
  return [v.width / 2 + (east - v.centerE) * v.pxPerM, v.height / 2 - (north - v.centerN) * v.pxPerM];
}

/** North/east [m] of a screen point [px]. */
export function fromScreen(v: View, x: number, y: number): [number, number] {
  return [v.centerN - (y - v.height / 2) / v.pxPerM, v.centerE + (x - v.width / 2) / v.pxPerM];
}

/** The view that holds every point (north, east) [m] with a margin [px]; 500 m across at least. */
export function fitView(points: Array<[number, number]>, width: number, height: number, margin = 30): View {
  let minN = -250, maxN = 250, minE = -250, maxE = 250;
  for (const [n, e] of points) {
    minN = Math.min(minN, n); maxN = Math.max(maxN, n);
    minE = Math.min(minE, e); maxE = Math.max(maxE, e);
  }
  const spanN = maxN - minN, spanE = maxE - minE;
  const pxPerM = Math.min((width - 2 * margin) / spanE, (height - 2 * margin) / spanN);
  return { centerN: (minN + maxN) / 2, centerE: (minE + maxE) / 2, pxPerM: Math.max(pxPerM, 1e-6), width, height };
}

/** The scale bar: the largest 1-2-5 x 10^k metres no longer than maxPx, and its length [px]. */
export function scaleBar(pxPerM: number, maxPx: number): { metres: number; px: number; label: string } {
  const raw = maxPx / pxPerM;
  const decade = Math.pow(10, Math.floor(Math.log10(raw)));
  let metres = decade;
  for (const f of [1, 2, 5]) if (f * decade <= raw) metres = f * decade;
  const label = metres >= 1000 ? `${metres / 1000} km` : `${metres} m`;
  return { metres, px: metres * pxPerM, label };
}

/** Grid spacing [m]: the scale bar's step for lines at least minPx apart. */
export function gridStep(pxPerM: number, minPx = 60): number {
  const raw = minPx / pxPerM;
  const decade = Math.pow(10, Math.ceil(Math.log10(raw)));
  for (const f of [0.1, 0.2, 0.5, 1]) if (f * decade >= raw) return f * decade;
  return decade;
}

/** A trail bounded in time: the points of the last ``keepS`` seconds (and at most ``maxPoints``). */
export class Trail {
  points: TrailPoint[] = [];
  constructor(public keepS = 300, public maxPoints = 6000) {}
  add(p: TrailPoint): void {
    const last = this.points[this.points.length - 1];
    if (last !== undefined && p[0] < last[0]) this.points = []; // time went back: a seek
    this.points.push(p);
    const t0 = p[0] - this.keepS;
    let drop = 0;
    while (drop < this.points.length && (this.points[drop][0] < t0 || this.points.length - drop > this.maxPoints)) drop++;
    if (drop) this.points.splice(0, drop);
  }
  reset(points: TrailPoint[]): void {
    this.points = [];
    for (const p of points) this.add(p);
  }
}

/** The wind's speed [m/s] and the direction it blows FROM [deg true] of its NED velocity. */
export function windFrom(windN: number, windE: number): { speed: number; fromDeg: number } {
  const speed = Math.hypot(windN, windE);
  const fromDeg = (((Math.atan2(-windE, -windN) * 180) / Math.PI) % 360 + 360) % 360;
  return { speed, fromDeg };
}

const EARTH_RADIUS_M = 6378137.0; // WGS-84 equatorial radius (Web Mercator's sphere)

/** Slippy-map tile x, y (fractional) at zoom z of a latitude/longitude [deg] (OSM's scheme). */
export function tileXY(latDeg: number, lonDeg: number, z: number): [number, number] {
  const n = Math.pow(2, z);
  const lat = (latDeg * Math.PI) / 180;
  const x = ((lonDeg + 180) / 360) * n;
  const y = ((1 - Math.log(Math.tan(lat) + 1 / Math.cos(lat)) / Math.PI) / 2) * n;
  return [x, y];
}

/** Latitude/longitude [deg] of a tile corner (x, y at zoom z). */
export function tileLatLon(x: number, y: number, z: number): [number, number] {
  const n = Math.pow(2, z);
  const lon = (x / n) * 360 - 180;
  const lat = (Math.atan(Math.sinh(Math.PI * (1 - (2 * y) / n))) * 180) / Math.PI;
  return [lat, lon];
}

/** The zoom whose tiles (256 px) show about pxPerM at a latitude [deg]. */
export function tileZoom(pxPerM: number, latDeg: number): number {
  const metresPerTile = 256 / pxPerM;
  const z = Math.log2((2 * Math.PI * EARTH_RADIUS_M * Math.cos((latDeg * Math.PI) / 180)) / metresPerTile);
  return Math.max(0, Math.min(19, Math.round(z)));
}

/** North/east [m] of home of a latitude/longitude [deg] (a flat earth about home, as LocalFrame). */
export function latLonToNE(home: { lat_deg: number; lon_deg: number }, latDeg: number, lonDeg: number): [number, number] {
  const k = (Math.PI / 180) * EARTH_RADIUS_M;
  return [(latDeg - home.lat_deg) * k, (lonDeg - home.lon_deg) * k * Math.cos((home.lat_deg * Math.PI) / 180)];
}

/** A number for a readout: fixed decimals, "--" when missing. */
export function fmt(value: number | null | undefined, decimals = 1): string {
  return value === null || value === undefined || !Number.isFinite(value) ? "--" : value.toFixed(decimals);
}

/** m:ss.s of a time [s]. */
export function clock(t: number): string {
  if (!Number.isFinite(t)) return "--";
  const m = Math.floor(t / 60);
  const s = t - 60 * m;
  return `${m}:${s.toFixed(1).padStart(4, "0")}`;
}
