// The primary flight display on one canvas: the attitude indicator in the middle,
// the airspeed tape left and the altitude tape right (each with its target bug),
// the heading strip below and the vertical-speed scale at the right edge.
import type { Frame } from "./logic";

const SKY = "#3a78c2", GROUND = "#7a5a32", INK = "#ffffff", BUG = "#e046e0";
const PX_PER_DEG_PITCH = 4; // the attitude indicator's pitch ladder [px per degree]

export function drawInstruments(canvas: HTMLCanvasElement, f: Frame | null): void {
  const g = canvas.getContext("2d");
  if (g === null) return;
  const W = canvas.width, H = canvas.height;
  g.fillStyle = "#000";
  g.fillRect(0, 0, W, H);
  if (f === null) return;
  const tapeW = 70, headH = 36;
  const cx = W / 2, cy = (H - headH) / 2, adiW = W - 2 * tapeW - 40, adiH = H - headH;
  // attitude: sky and ground rotated by roll, shifted by pitch
  g.save();
  g.beginPath();
  g.rect(cx - adiW / 2, 0, adiW, adiH);
  g.clip();
  g.translate(cx, cy);
  g.rotate((-f.roll_deg * Math.PI) / 180);
  const shift = f.pitch_deg * PX_PER_DEG_PITCH;
  g.fillStyle = SKY;
  g.fillRect(-W, -2 * H + shift, 2 * W, 2 * H);
  g.fillStyle = GROUND;
  g.fillRect(-W, shift, 2 * W, 2 * H);
  g.strokeStyle = INK;
  g.fillStyle = INK;
  g.lineWidth = 1;
  g.font = "10px sans-serif";
  for (let p = -30; p <= 30; p += 5) {
    if (p === 0) continue;
    const y = shift - p * PX_PER_DEG_PITCH;
    const half = p % 10 === 0 ? 30 : 15;
    g.beginPath();
    g.moveTo(-half, y);
    g.lineTo(half, y);
    g.stroke();
    if (p % 10 === 0) g.fillText(String(p), half + 4, y + 3);
  }
  g.beginPath();
  g.moveTo(-W, shift);
  g.lineTo(W, shift);
  g.stroke();
  g.restore();
  // the aircraft reference
  g.strokeStyle = "#ffd000";
  g.lineWidth = 3;
  g.beginPath();
  g.moveTo(cx - 50, cy); g.lineTo(cx - 15, cy); g.lineTo(cx - 8, cy + 8);
  g.moveTo(cx + 50, cy); g.lineTo(cx + 15, cy); g.lineTo(cx + 8, cy + 8);
  g.stroke();
  // roll pointer
  g.save();
  g.translate(cx, cy);
  g.rotate((-f.roll_deg * Math.PI) / 180);
  g.fillStyle = INK;
  g.beginPath();
  g.moveTo(0, -adiH / 2 + 4); g.lineTo(-6, -adiH / 2 + 14); g.lineTo(6, -adiH / 2 + 14);
  g.fill();
  g.restore();
  const cas = f.cas_mps ?? f.tas_mps;
  tape(g, 0, 0, tapeW, adiH, cas, 2, 10, f.target_airspeed_mps ?? null, "m/s");
  tape(g, W - tapeW - 36, 0, tapeW, adiH, f.alt_m, 0.5, 50, f.target_alt_m ?? null, "m");
  vsScale(g, W - 34, 0, 34, adiH, f.vs_mps);
  headingStrip(g, 0, adiH, W, headH, f.heading_deg);
}

function tape(g: CanvasRenderingContext2D, x: number, y: number, w: number, h: number, value: number,
  pxPerUnit: number, step: number, target: number | null, unit: string): void {
  g.save();
  g.beginPath();
  g.rect(x, y, w, h);
  g.clip();
  g.fillStyle = "#222a33";
  g.fillRect(x, y, w, h);
  const mid = y + h / 2;
  g.strokeStyle = INK;
  g.fillStyle = INK;
  g.font = "11px sans-serif";
  const first = Math.floor((value - h / 2 / pxPerUnit) / step) * step;
  for (let v = first; v <= value + h / 2 / pxPerUnit; v += step) {
    const ty = mid - (v - value) * pxPerUnit;
    g.beginPath();
    g.moveTo(x + w - 12, ty); g.lineTo(x + w, ty);
    g.stroke();
    g.fillText(String(Math.round(v)), x + 4, ty + 4);
  }
  if (target !== null && Number.isFinite(target)) {
    const ty = Math.max(y + 4, Math.min(y + h - 4, mid - (target - value) * pxPerUnit));
    g.fillStyle = BUG;
    g.fillRect(x + w - 8, ty - 4, 8, 8);
  }
  g.fillStyle = "#000";
  g.fillRect(x, mid - 11, w, 22);
  g.strokeRect(x, mid - 11, w, 22);
  g.fillStyle = INK;
  g.font = "bold 13px sans-serif";
  g.fillText(`${value.toFixed(0)} ${unit}`, x + 4, mid + 5);
  g.restore();
}

function vsScale(g: CanvasRenderingContext2D, x: number, y: number, w: number, h: number, vs: number): void {
  const full = 10; // m/s at the scale's ends
  const mid = y + h / 2;
  g.fillStyle = "#222a33";
  g.fillRect(x, y, w, h);
  g.strokeStyle = INK;
  for (const v of [-10, -5, 0, 5, 10]) {
    const ty = mid - (v / full) * (h / 2 - 8);
    g.beginPath(); g.moveTo(x, ty); g.lineTo(x + 6, ty); g.stroke();
  }
  const ty = mid - (Math.max(-full, Math.min(full, vs)) / full) * (h / 2 - 8);
  g.strokeStyle = "#7fd67f";
  g.lineWidth = 3;
  g.beginPath(); g.moveTo(x + 2, mid); g.lineTo(x + w - 2, ty); g.stroke();
  g.lineWidth = 1;
  g.fillStyle = INK;
  g.font = "10px sans-serif";
  g.fillText(vs.toFixed(1), x + 2, y + 12);
}

function headingStrip(g: CanvasRenderingContext2D, x: number, y: number, w: number, h: number, hdg: number): void {
  g.fillStyle = "#222a33";
  g.fillRect(x, y, w, h);
  g.strokeStyle = INK;
  g.fillStyle = INK;
  g.font = "11px sans-serif";
  const pxPerDeg = 4;
  const names: Record<number, string> = { 0: "N", 90: "E", 180: "S", 270: "W" };
  for (let d = Math.floor((hdg - 60) / 10) * 10; d <= hdg + 60; d += 10) {
    const tx = x + w / 2 + (d - hdg) * pxPerDeg;
    const deg = ((d % 360) + 360) % 360;
    g.beginPath(); g.moveTo(tx, y); g.lineTo(tx, y + 8); g.stroke();
    g.fillText(names[deg] ?? String(deg / 10), tx - 6, y + 22);
  }
  g.fillStyle = "#ffd000";
  g.beginPath();
  g.moveTo(x + w / 2, y + 2); g.lineTo(x + w / 2 - 6, y - 6); g.lineTo(x + w / 2 + 6, y - 6);
  g.fill();
  g.fillStyle = INK;
  g.font = "bold 12px sans-serif";
  g.fillText(`${hdg.toFixed(0).padStart(3, "0")}°`, x + w / 2 - 14, y + h - 2);
}
