// Builds the dashboard into fleetd/dashboard/static (committed: a station installed from the wheel
// serves it with no Node.js and no internet).  `node build.mjs [OUTDIR]`; `make web` runs it.
import { build } from "esbuild";
import { copyFileSync, mkdirSync, readdirSync, readFileSync, writeFileSync } from "node:fs";
import { dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
const out = resolve(process.argv[2] ?? join(here, "..", "fleetd", "dashboard", "static"));
mkdirSync(join(out, "images"), { recursive: true });

await build({
  entryPoints: [join(here, "src", "main.ts")],
  bundle: true,
  format: "iife",
  target: "es2022",
  minify: true,
  legalComments: "eof",
  outfile: join(out, "app.js"),
  logLevel: "warning",
});
// Leaflet's stylesheet and marker images, then ours: one CSS file, no outside URL.
const leafletDir = join(here, "node_modules", "leaflet", "dist");
const css = readFileSync(join(leafletDir, "leaflet.css"), "utf8") + "\n" + readFileSync(join(here, "src", "app.css"), "utf8");
writeFileSync(join(out, "app.css"), css);
for (const f of readdirSync(join(leafletDir, "images"))) copyFileSync(join(leafletDir, "images", f), join(out, "images", f));
copyFileSync(join(here, "src", "index.html"), join(out, "index.html"));
