// Validates glTF files (.glb, or .gltf with its external buffers) with the Khronos
// glTF-Validator; prints every message and exits non-zero on any error, warning or info.
import { readFile } from "node:fs/promises";
import path from "node:path";
import { createRequire } from "node:module";

const require = createRequire(import.meta.url);
const validator = require("./node/node_modules/gltf-validator");

const files = process.argv.slice(2);
if (files.length === 0) {
    console.error("usage: node validate-gltf.mjs FILE.glb|FILE.gltf ...");
    process.exit(2);
}
let failed = 0;
for (const file of files) {
    const bytes = new Uint8Array(await readFile(file));
    const report = await validator.validateBytes(bytes, {
        uri: path.basename(file),
        maxIssues: 100,
        externalResourceFunction: (uri) =>
            readFile(path.join(path.dirname(file), decodeURIComponent(uri))).then(
                (b) => new Uint8Array(b),
            ),
    });
    const i = report.issues;
    const bad = i.numErrors + i.numWarnings + i.numInfos;
    const info = report.info ?? {};
    console.log(
        `${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ` +
            `${i.numHints} hints (${info.drawCallCount ?? 0} draw calls, ` +
            `${info.totalVertexCount ?? 0} vertices, ${info.totalTriangleCount ?? 0} triangles)`,
    );
    for (const m of i.messages) {
        const sev = ["error", "warning", "info", "hint"][m.severity];
        console.log(`  ${sev} ${m.code} at ${m.pointer ?? m.offset ?? ""}: ${m.message}`);
    }
    if (bad > 0) failed++;
}
if (failed > 0) {
    console.error(`glTF-Validator: ${failed} of ${files.length} files have errors, warnings or infos`);
    process.exit(1);
}
console.log(`glTF-Validator: ${files.length} files clean (0 errors, 0 warnings, 0 infos)`);
