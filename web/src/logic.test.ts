import { describe, expect, it } from "vitest";
import { Trail, fitView, fromScreen, gridStep, scaleBar, tileLatLon, tileXY, toScreen, windFrom } from "./logic";

describe("the 2D view's transform", () => {
  it("puts north up and east right, and inverts", () => {
    const v = { centerN: 100, centerE: -50, pxPerM: 0.5, width: 800, height: 600 };
    expect(toScreen(v, 100, -50)).toEqual([400, 300]);
    const [x, y] = toScreen(v, 300, 150);
    expect(x).toBeCloseTo(500);
    expect(y).toBeCloseTo(200);
    const [n, e] = fromScreen(v, x, y);
    expect(n).toBeCloseTo(300);
    expect(e).toBeCloseTo(150);
  });
  it("fits every point with the margin", () => {
    const v = fitView([[0, 0], [2000, 1000]], 400, 400, 20);
    for (const [n, e] of [[0, 0], [2000, 1000]]) {
      const [x, y] = toScreen(v, n, e);
      expect(x).toBeGreaterThanOrEqual(19.99);
      expect(x).toBeLessThanOrEqual(380.01);
      expect(y).toBeGreaterThanOrEqual(19.99);
      expect(y).toBeLessThanOrEqual(380.01);
    }
  });
});

describe("the scale bar and grid", () => {
  it("takes the largest 1-2-5 length that fits", () => {
    expect(scaleBar(0.1, 120)).toMatchObject({ metres: 1000, label: "1 km" });
    expect(scaleBar(0.1, 250)).toMatchObject({ metres: 2000, label: "2 km" });
    expect(scaleBar(1, 80).metres).toBe(50);
    expect(scaleBar(1, 80).px).toBe(50);
  });
  it("spaces grid lines at least the minimum apart", () => {
    expect(gridStep(0.1, 60)).toBe(1000);
    expect(gridStep(1, 60)).toBe(100);
    expect(gridStep(0.05, 60) * 0.05).toBeGreaterThanOrEqual(60);
  });
});

describe("the trail", () => {
  it("keeps only the last seconds and starts again when time goes back", () => {
    const trail = new Trail(10, 1000);
    for (let t = 0; t <= 30; t += 1) trail.add([t, t, 0, 0]);
    expect(trail.points[0][0]).toBe(20);
    expect(trail.points.length).toBe(11);
    trail.add([5, 0, 0, 0]);
    expect(trail.points).toEqual([[5, 0, 0, 0]]);
  });
  it("is bounded in points", () => {
    const trail = new Trail(1e9, 100);
    for (let t = 0; t < 1000; t += 1) trail.add([t, 0, 0, 0]);
    expect(trail.points.length).toBe(100);
  });
});

describe("wind and tiles", () => {
  it("names the wind by where it blows from", () => {
    // air moving south (north velocity negative): a north wind, from 0 deg
    expect(windFrom(-5, 0).fromDeg).toBeCloseTo(0);
    expect(windFrom(0, 5).fromDeg).toBeCloseTo(270);
    expect(windFrom(3, 4).speed).toBeCloseTo(5);
  });
  it("maps tiles both ways (OSM slippy-map scheme)", () => {
    const [x, y] = tileXY(35.1452, -106.7953, 12);
    const [lat, lon] = tileLatLon(x, y, 12);
    expect(lat).toBeCloseTo(35.1452, 6);
    expect(lon).toBeCloseTo(-106.7953, 6);
    expect(tileXY(0, 0, 1)).toEqual([1, 1]);
  });
});
