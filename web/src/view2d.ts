// The 2D view: the local metric frame (north up), grid, scale bar, runway, home,
// the mission's waypoints and loiter circles, the trail, the aircraft symbol on its
// true heading and the wind arrow; a tile URL (?tiles=https://host/{z}/{x}/{y}.png)
// draws map tiles beneath, when given (nothing is fetched without one).
import {
  type Frame, type Scene, type Trail, type View, fitView, gridStep, latLonToNE, scaleBar,
  tileLatLon, tileXY, tileZoom, toScreen, windFrom,
} from "./logic";

const tiles = new Map<string, HTMLImageElement>();
const MAX_TILES = 400; // images kept (a few zoom levels of the 9 x 9 about home)

export class MapView {
  view: View | null = null;
  dirty: (() => void) | null = null; // called when a tile arrives: draw again
  constructor(public canvas: HTMLCanvasElement, public tileUrl: string | null) {
    canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      if (this.view !== null) this.view.pxPerM *= e.deltaY < 0 ? 1.25 : 0.8;
    }, { passive: false });
    canvas.addEventListener("dblclick", () => { this.view = null; });
  }

  draw(scene: Scene | null, trail: Trail, f: Frame | null): void {
    const c = this.canvas;
    const w = c.clientWidth, h = c.clientHeight;
    if (c.width !== w || c.height !== h) { c.width = w; c.height = h; this.view = null; }
    const g = c.getContext("2d");
    if (g === null) return;
    if (this.view === null) {
      const pts: Array<[number, number]> = [[0, 0]];
      for (const it of scene?.items ?? []) {
        if (!it.positioned) continue;
        const r = it.loiter_radius_m ?? 0;
        pts.push([it.north_m - r, it.east_m - r], [it.north_m + r, it.east_m + r]);
      }
      for (const p of trail.points) pts.push([p[1], p[2]]);
      this.view = fitView(pts, w, h, 60);
    }
    const v = { ...this.view, width: w, height: h };
    g.fillStyle = "#18212b";
    g.fillRect(0, 0, w, h);
    if (this.tileUrl !== null && scene !== null) this.drawTiles(g, v, scene);
    this.drawGrid(g, v);
    if (scene !== null) this.drawScene(g, v, scene, f);
    g.strokeStyle = "#ffb347";
    g.lineWidth = 2;
    g.beginPath();
    trail.points.forEach((p, i) => {
      const [x, y] = toScreen(v, p[1], p[2]);
      if (i === 0) g.moveTo(x, y); else g.lineTo(x, y);
    });
    g.stroke();
    if (f !== null) this.drawAircraft(g, v, f);
    this.drawScale(g, v);
    if (f !== null) this.drawWind(g, w, f);
  }

  drawTiles(g: CanvasRenderingContext2D, v: View, scene: Scene): void {
    const z = tileZoom(v.pxPerM, scene.home.lat_deg);
    const [cx, cy] = tileXY(scene.home.lat_deg, scene.home.lon_deg, z);
    for (let dx = -4; dx <= 4; dx++) for (let dy = -4; dy <= 4; dy++) {
      const tx = Math.floor(cx) + dx, ty = Math.floor(cy) + dy;
      const url = this.tileUrl!.replace("{z}", String(z)).replace("{x}", String(tx)).replace("{y}", String(ty));
      let img = tiles.get(url);
      if (img === undefined) {
        if (tiles.size >= MAX_TILES) tiles.clear();
        img = new Image();
        img.onload = () => { this.dirty?.(); };
        img.src = url;
        tiles.set(url, img);
      }
      if (!img.complete || img.naturalWidth === 0) continue;
      const [lat0, lon0] = tileLatLon(tx, ty, z), [lat1, lon1] = tileLatLon(tx + 1, ty + 1, z);
      const [n0, e0] = latLonToNE(scene.home, lat0, lon0), [n1, e1] = latLonToNE(scene.home, lat1, lon1);
      const [x0, y0] = toScreen(v, n0, e0), [x1, y1] = toScreen(v, n1, e1);
      g.drawImage(img, x0, y0, x1 - x0, y1 - y0);
    }
  }

  drawGrid(g: CanvasRenderingContext2D, v: View): void {
    const step = gridStep(v.pxPerM);
    g.strokeStyle = "#26323f";
    g.lineWidth = 1;
    const halfE = v.width / 2 / v.pxPerM, halfN = v.height / 2 / v.pxPerM;
    for (let e = Math.ceil((v.centerE - halfE) / step) * step; e <= v.centerE + halfE; e += step) {
      const [x] = toScreen(v, 0, e);
      g.beginPath(); g.moveTo(x, 0); g.lineTo(x, v.height); g.stroke();
    }
    for (let n = Math.ceil((v.centerN - halfN) / step) * step; n <= v.centerN + halfN; n += step) {
      const [, y] = toScreen(v, n, 0);
      g.beginPath(); g.moveTo(0, y); g.lineTo(v.width, y); g.stroke();
    }
  }

  drawScene(g: CanvasRenderingContext2D, v: View, s: Scene, f: Frame | null): void {
    const r = s.runway, hd = (r.heading_deg * Math.PI) / 180;
    const along = (d: number, side: number): [number, number] =>
      toScreen(v, d * Math.cos(hd) - side * Math.sin(hd), d * Math.sin(hd) + side * Math.cos(hd));
    g.fillStyle = "#555c66";
    g.beginPath();
    const a = -r.behind_home_m, b = r.length_m - r.behind_home_m, half = Math.max(r.width_m / 2, 2 / v.pxPerM);
    for (const [d, sd] of [[a, -half], [b, -half], [b, half], [a, half]]) { const [x, y] = along(d, sd); g.lineTo(x, y); }
    g.closePath();
    g.fill();
    const [hx, hy] = toScreen(v, 0, 0);
    g.strokeStyle = "#7fd67f";
    g.lineWidth = 2;
    g.beginPath(); g.arc(hx, hy, 7, 0, 2 * Math.PI); g.stroke();
    g.fillStyle = "#7fd67f";
    g.font = "11px sans-serif";
    g.fillText("H", hx - 4, hy + 4);
    let prev: [number, number] | null = null;
    g.font = "11px sans-serif";
    for (const it of s.items) {
      if (!it.positioned) continue;
      const [x, y] = toScreen(v, it.north_m, it.east_m);
      g.strokeStyle = "#5fa8ff";
      g.lineWidth = 1;
      if (prev !== null && it.command !== "NAV_RETURN_TO_LAUNCH") {
        g.setLineDash([6, 4]);
        g.beginPath(); g.moveTo(prev[0], prev[1]); g.lineTo(x, y); g.stroke();
        g.setLineDash([]);
      }
      if (it.loiter_radius_m !== null) {
        g.beginPath(); g.arc(x, y, it.loiter_radius_m * v.pxPerM, 0, 2 * Math.PI); g.stroke();
      }
      const current = f !== null && f.current === it.seq;
      g.fillStyle = current ? "#ff5fd2" : "#5fa8ff";
      g.beginPath(); g.arc(x, y, current ? 6 : 4, 0, 2 * Math.PI); g.fill();
      g.fillText(`${it.seq} ${it.command.replace("NAV_", "")} ${it.alt_m.toFixed(0)} m`, x + 7, y - 6);
      if (it.command !== "NAV_RETURN_TO_LAUNCH") prev = [x, y];
    }
  }

  drawAircraft(g: CanvasRenderingContext2D, v: View, f: Frame): void {
    const [x, y] = toScreen(v, f.north_m, f.east_m);
    g.save();
    g.translate(x, y);
    g.rotate((f.heading_deg * Math.PI) / 180); // heading true, clockwise from north (up)
    g.fillStyle = "#ffffff";
    g.strokeStyle = "#000000";
    g.lineWidth = 1;
    g.beginPath();
    g.moveTo(0, -12); g.lineTo(2, -4); g.lineTo(12, 0); g.lineTo(12, 2); g.lineTo(2, 1);
    g.lineTo(1, 8); g.lineTo(5, 11); g.lineTo(-5, 11); g.lineTo(-1, 8); g.lineTo(-2, 1);
    g.lineTo(-12, 2); g.lineTo(-12, 0); g.lineTo(-2, -4);
    g.closePath();
    g.fill();
    g.stroke();
    g.restore();
  }

  drawScale(g: CanvasRenderingContext2D, v: View): void {
    const bar = scaleBar(v.pxPerM, 160);
    const x = 14, y = v.height - 16;
    g.strokeStyle = "#ffffff";
    g.fillStyle = "#ffffff";
    g.lineWidth = 2;
    g.beginPath(); g.moveTo(x, y - 5); g.lineTo(x, y); g.lineTo(x + bar.px, y); g.lineTo(x + bar.px, y - 5); g.stroke();
    g.font = "11px sans-serif";
    g.fillText(bar.label, x + 4, y - 6);
    g.fillText("N", v.width - 20, 20);
    g.beginPath(); g.moveTo(v.width - 16, 26); g.lineTo(v.width - 16, 44); g.stroke();
  }

  drawWind(g: CanvasRenderingContext2D, w: number, f: Frame): void {
    const { speed, fromDeg } = windFrom(f.wind_n_mps, f.wind_e_mps);
    const cx = w - 50, cy = 90;
    g.fillStyle = "#ffffff";
    g.font = "11px sans-serif";
    g.fillText(`wind ${speed.toFixed(1)} m/s`, cx - 40, cy + 36);
    if (speed < 0.05) return;
    g.save();
    g.translate(cx, cy);
    g.rotate(((fromDeg + 180) * Math.PI) / 180); // the arrow points where the air goes
    g.strokeStyle = "#9fe0ff";
    g.lineWidth = 3;
    g.beginPath(); g.moveTo(0, 20); g.lineTo(0, -20); g.lineTo(-6, -12); g.moveTo(0, -20); g.lineTo(6, -12); g.stroke();
    g.restore();
  }
}
