// The page of sitl --web: built into the Python package (bridge/web/static), which
// the server serves and the wheel ships; nothing is fetched from a CDN at run time.
import { defineConfig } from "vite";

export default defineConfig({
  root: ".",
  base: "/",
  build: {
    outDir: "../bridge/web/static",
    emptyOutDir: true,
    chunkSizeWarningLimit: 1000,
    sourcemap: false,
  },
  test: { environment: "node", include: ["src/**/*.test.ts"] },
});
