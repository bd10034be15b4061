// Bundles the editor page (web/src) into proc3d/serve/static/editor.{js,css}.
//
//   node web/build.mjs [--node-modules DIR] [--outdir DIR]
//
// tools/web_build.sh runs this with the node_modules of a cache folder (outside the checkout) and,
// for --check, a temporary outdir. The output has no paths, timestamps or source maps, so two builds
// from the same sources and lock file are byte-identical.
import { readFile } from "node:fs/promises";
import path from "node:path";
import { fileURLToPath, pathToFileURL } from "node:url";

const webDir = path.dirname(fileURLToPath(import.meta.url));

function option(name, fallback) {
  const at = process.argv.indexOf(name);
  return at >= 0 && process.argv[at + 1] ? path.resolve(process.argv[at + 1]) : fallback;
}

const nodeModules = option("--node-modules", path.join(webDir, "node_modules"));
const outdir = option("--outdir", path.join(webDir, "..", "proc3d", "serve", "static"));

// esbuild itself comes from the same node_modules as the bundled packages.
const esbuildModule = await import(pathToFileURL(path.join(nodeModules, "esbuild", "lib", "main.js")).href);
const esbuild = esbuildModule.default ?? esbuildModule;

// lil-gui's package "exports" hide its stylesheet: resolve it by file name. Its icon font is a data:
// URL, which the server's Content-Security-Policy (no font-src) blocks, with a console error; drop
// it: the icons are plain Unicode characters (▾ ✓ ↕) that any font draws.
const lilGuiCss = {
  name: "lil-gui-css",
  setup(build) {
    build.onResolve({ filter: /^lil-gui\/dist\/lil-gui\.css$/ }, () => ({
      path: path.join(nodeModules, "lil-gui", "dist", "lil-gui.css"),
    }));
    build.onLoad({ filter: /lil-gui\.css$/ }, async (args) => {
      const css = await readFile(args.path, "utf8");
      const withoutFont = css.replace(/@font-face\s*\{[^}]*\}/g, "").replace(/font-family:\s*"lil-gui";/g, "");
      return { contents: withoutFont, loader: "css" };
    });
  },
};

await esbuild.build({
  absWorkingDir: webDir,
  entryPoints: { editor: "src/main.js" },
  outdir,
  bundle: true,
  minify: true,
  format: "iife",
  target: "es2020",
  platform: "browser",
  sourcemap: false,
  legalComments: "none",
  charset: "ascii",
  nodePaths: [nodeModules],
  plugins: [lilGuiCss],
  logLevel: "warning",
});
