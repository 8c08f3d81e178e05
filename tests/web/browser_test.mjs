// The operator page in Debian's chromium (headless, SwiftShader WebGL), driven by playwright-core.
// Run by run_browser_tests.cmake inside a network namespace of its own (only lo up).
//   node browser_test.mjs NPM_DIR CHROMIUM OSTEON FIXTURE WORK_DIR
// Every check prints "ok ..." or "FAIL ..."; the exit status is the number of failures.
import {createRequire} from "node:module";
import {spawn, execFileSync} from "node:child_process";
import {writeFileSync} from "node:fs";
import {join} from "node:path";

const [npmDir, chromiumPath, osteon, fixture, workDir] = process.argv.slice(2);
const {chromium} = createRequire(join(npmDir, "node_modules") + "/")("playwright-core");

let failures = 0;
function check(ok, what, detail = "") {
  console.log(`${ok ? "ok" : "FAIL"} ${what}${detail ? `: ${detail}` : ""}`);
  if (!ok) failures++;
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// A server process; resolves once it printed `pattern` (bounded: 20 s).
function startServer(cmd, args, stream, pattern) {
  const proc = spawn(cmd, args, {stdio: ["pipe", "pipe", "pipe"]});
  let text = "";
  const found = new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`${cmd}: no ${pattern} within 20 s:\n${text}`)), 20000);
    proc[stream].on("data", (d) => {
      text += d;
      const m = text.match(pattern);
      if (m) { clearTimeout(timer); resolve(m); }
    });
    proc.on("exit", (code) => reject(new Error(`${cmd} exited (${code}):\n${text}`)));
  });
  return {proc, found, output: () => text};
}

const chromiumArgs = [
  "--no-sandbox", "--disable-gpu-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
  "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
  "--disable-quic", "--disable-dev-shm-usage",
];
async function browser(extra = []) {
  return chromium.launch({executablePath: chromiumPath, headless: true, args: [...chromiumArgs, ...extra], timeout: 60000});
}

// The angle of every DOF row, as the page shows it (data-angle-deg), once all are filled.
async function angles(page) {
  await page.waitForFunction(() => {
    const rows = [...document.querySelectorAll("[data-joint][data-dof]")];
    return rows.length > 0 && rows.every((r) => r.dataset.angleDeg !== "");
  }, null, {timeout: 15000});
  return page.$$eval("[data-joint][data-dof]", (rows) =>
    rows.map((r) => [`${r.dataset.joint}/${r.dataset.dof}`, Number(r.dataset.angleDeg)]));
}

// Pixels of a PNG that differ from its most common colour (the background, whatever it is: a
// canvas never drawn is uniform too), decoded by the browser from the screenshot's bytes.
async function pixelsOffBackground(b, png) {
  const page = await b.newPage();
  const n = await page.evaluate(async (data) => {
    const img = new Image();
    img.src = `data:image/png;base64,${data}`;
    await img.decode();
    const c = document.createElement("canvas");
    c.width = img.width;
    c.height = img.height;
    const g = c.getContext("2d");
    g.drawImage(img, 0, 0);
    const px = g.getImageData(0, 0, c.width, c.height).data;
    const counts = new Map();
    for (let i = 0; i < px.length; i += 4) {
      const k = (px[i] << 16) | (px[i + 1] << 8) | px[i + 2];
      counts.set(k, (counts.get(k) ?? 0) + 1);
    }
    const bgKey = [...counts].sort((a, b) => b[1] - a[1])[0][0];
    const bg = [bgKey >> 16, (bgKey >> 8) & 255, bgKey & 255];
    let other = 0;
    for (let i = 0; i < px.length; i += 4)
      if (Math.abs(px[i] - bg[0]) + Math.abs(px[i + 1] - bg[1]) + Math.abs(px[i + 2] - bg[2]) > 24) other++;
    return {other, total: px.length / 4, bg};
  }, png.toString("base64"));
  await page.close();
  return n;
}

async function demoTests() {
  // The 13 bones of the built-in model, from `osteon frames` (the anatomy's frames, not the page's server).
  const frames = JSON.parse(execFileSync(osteon, ["frames", "--builtin", "-q"]).toString());
  const boneNames = (Array.isArray(frames) ? frames : frames.bones).map((f) => f.name ?? f.bone);
  check(boneNames.length === 13, "osteon frames --builtin has 13 bones", boneNames.join(" "));

  const demo = startServer(osteon, ["demo", "--web", "127.0.0.1:0", "-q"], "stderr", /operator page on (http:\/\/\S+)/);
  const [, url] = await demo.found;
  check(url.startsWith("http://127.0.0.1:"), "osteon demo --web 127.0.0.1:0 serves on loopback", url);
  const b = await browser();
  try {
    const page = await b.newPage({viewport: {width: 1400, height: 1100}});
    const errors = [];
    page.on("pageerror", (e) => errors.push(String(e)));
    await page.goto(url);
    await page.waitForFunction((n) => document.querySelectorAll("[data-bone]").length >= n, 13, {timeout: 15000});
    const shown = await page.$$eval("[data-bone]", (els) => els.map((e) => e.dataset.bone));
    const missing = boneNames.filter((n) => !shown.includes(n));
    check(missing.length === 0 && shown.length === 13, "an element with data-bone for each of the 13 bones",
          missing.length ? `missing ${missing}` : shown.join(" "));
    const first = new Map(await angles(page));
    check(first.size >= 13 && [...first.values()].every(Number.isFinite), "every DOF row has a numeric data-angle-deg",
          `${first.size} rows`);
    // Update rate as the page received it.
    await page.waitForFunction(() => /^\d/.test(document.getElementById("loop-updates").textContent), null, {timeout: 5000});
    await sleep(1500);
    const rate = parseFloat(await page.textContent("#loop-updates"));
    // The server sends at 40 Hz; the check is loose (a loaded 2-core machine, software
    // rendering); the rate seen is printed, and measured in the README.
    check(rate >= 5, "WebSocket updates keep coming (40 Hz sent)", `${rate} per second received by the page`);
    // The 3D view: WebGL (SwiftShader) is there, and the canvas is not blank.
    const webgl = await page.evaluate(() => document.body.dataset.webgl !== "unavailable" && !!document.querySelector("#view canvas"));
    check(webgl, "the 3D view runs (WebGL through SwiftShader)", await page.textContent("#view"));
    if (webgl) {
      const box = await page.locator("#view canvas").boundingBox();
      const shot = await page.screenshot({clip: box});
      writeFileSync(join(workDir, "view3d.png"), shot);
      const {other, total, bg} = await pixelsOffBackground(b, shot);
      check(other > total * 0.002, "the 3D view's screenshot is not blank",
            `${other} of ${total} pixels differ from its background rgb(${bg})`);
    }
    await page.screenshot({path: join(workDir, "operator-page.png"), fullPage: true});
    check(true, "screenshot written", join(workDir, "operator-page.png"));

    // A second load a second later: the angles moved.
    await sleep(1000);
    await page.reload();
    const second = new Map(await angles(page));
    const changed = [...second].filter(([k, v]) => first.has(k) && Math.abs(first.get(k) - v) > 0.01).length;
    check(changed >= 5, "data-angle-deg values change between two loads one second apart", `${changed} of ${second.size} DOFs moved`);
    check(errors.length === 0, "no script errors", errors.join("; "));
  } finally {
    await b.close();
  }
  // Without WebGL the tables are still the page.
  const plain = await browser(["--disable-3d-apis", "--disable-webgl"]);
  try {
    const page = await plain.newPage();
    await page.goto(url);
    await page.waitForFunction(() => document.body.dataset.webgl === "unavailable", null, {timeout: 15000});
    const n = (await angles(page)).length;
    const bones = await page.$$eval("[data-bone]", (els) => els.length);
    check(bones === 13 && n >= 13, "without WebGL the tables are shown", `${bones} bones, ${n} DOF rows; ${await page.textContent("#view")}`);
  } finally {
    await plain.close();
  }
  demo.proc.kill("SIGINT");
}

async function fixtureTests() {
  const fx = startServer(fixture, [join(workDir, "calibration.toml")], "stdout", /url (\S+)\ntoken (\S+)\n/);
  const [, url, token] = await fx.found;
  const b = await browser();
  const command = async (c) => {
    const before = fx.output().length;
    fx.proc.stdin.write(`${c}\n`);
    for (let i = 0; i < 200 && !fx.output().slice(before).includes(`ok ${c}`); i++) await sleep(10);
  };
  try {
    const page = await b.newPage({viewport: {width: 1400, height: 1100}});
    await page.goto(url);
    await angles(page);
    const knee = "[data-joint][data-dof]:has(td:nth-child(5):text-is('knee_l'))";
    const hip = "[data-joint][data-dof]:has(td:nth-child(5):text-is('hip_flexion_l'))";
    await page.waitForFunction(() => document.querySelector("[data-transport='1']")?.dataset.state === "up", null, {timeout: 10000});
    check(await page.getAttribute(knee, "data-state") === "fresh", "knee_l is fresh while its transport is up");

    // Transport 1 (the knees) taken down: the knee turns stale within its 50 ms timeout (plus
    // the page's delivery: one update, 25 ms, and the browser's rendering; loose: a loaded
    // 2-core machine), the link reads down.
    // The moment the page shows it, from a MutationObserver in the page (wall clock, as here).
    const kneeRow = await page.$(knee);
    const shownStale = kneeRow.evaluate((row) => new Promise((resolve) => {
      new MutationObserver(() => { if (row.dataset.state === "stale") resolve(Date.now()); })
        .observe(row, {attributes: true, attributeFilter: ["data-state"]});
    }));
    const t0 = Date.now();
    await command("down 1");
    const staleAfter = await Promise.race([shownStale, sleep(5000).then(() => Infinity)]) - t0;
    check(staleAfter < 50 + 1500, "a joint whose source stops turns stale within its timeout",
          `shown stale ${staleAfter} ms after its transport went down (timeout 50 ms)`);
    await page.waitForSelector("[data-transport='1'][data-state='down']", {timeout: 5000});
    check(true, "the transport taken down shows it", await page.textContent("[data-transport='1']"));
    check(await page.getAttribute(hip, "data-state") === "fresh" &&
          await page.getAttribute("[data-transport='0']", "data-state") === "up",
          "the other transport and its joints stay live");
    const label = await page.locator("[data-label-bone]:not([hidden])").allTextContents();
    check(label.some((t) => /stale/.test(t)), "the 3D view labels the stale bone", label.join(", "));
    await page.screenshot({path: join(workDir, "operator-page-stale.png"), fullPage: true});
    await command("up 1");
    await page.waitForSelector(`${knee}[data-state='fresh']`, {timeout: 5000});
    check(true, "the knee is fresh again once its transport is back up");

    // The one action: refused without the token, done with it.
    await page.fill("#token", "0".repeat(32));
    await page.click("#capture");
    await page.waitForFunction(() => document.getElementById("capture-result").textContent !== "", null, {timeout: 5000});
    const refused = await page.textContent("#capture-result");
    check(/token/.test(refused) && await page.getAttribute("#capture-result", "class") === "error",
          "capture zero with a wrong token is refused", refused);
    await page.fill("#token", token);
    await page.click("#capture");
    await page.waitForFunction(() => document.getElementById("capture-result").className === "ok", null, {timeout: 5000});
    const done = await page.textContent("#capture-result");
    check(/zero of 30 channels/.test(done), "capture zero with the token", done);
  } finally {
    await b.close();
    fx.proc.stdin.end("quit\n");
  }
}

try {
  await demoTests();
  await fixtureTests();
} catch (e) {
  check(false, "browser tests ran", e.stack ?? String(e));
}
process.exit(failures);
