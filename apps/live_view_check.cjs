// Drives the live view of `meshsteer live` in headless Chromium (playwright-core, Debian's
// /usr/bin/chromium) for apps_live_commands_test: waits until the page has shown mesh frames,
// takes two screenshots some frames apart, and prints what the page showed as JSON.
//
//   node live_view_check.cjs URL OUT_DIR NODE_MODULES_DIR
const path = require('path');
const [url, outDir, modules] = process.argv.slice(2);
const { chromium } = require(path.join(modules, 'playwright-core'));

(async () => {
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync',
           '--enable-unsafe-swiftshader', '--use-angle=swiftshader'],
  });
  const errors = [];
  const result = { errors };
  try {
    const page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
    page.on('pageerror', e => errors.push(String(e)));
    page.on('console', m => { if (m.type() === 'error') errors.push(m.text()); });
    await page.goto(url);
    const state = () => page.evaluate(() => {
      const s = document.getElementById('status');
      const imgs = [...document.querySelectorAll('#cams img')];
      return { frame: Number(s.dataset.frame), shown: Number(s.dataset.shown), text: s.textContent,
               cameras: imgs.length,
               // Images that arrived at least once (a refresh in flight may blank one for a moment).
               camera_images: imgs.filter(i => Number(i.dataset.loads) > 0).length };
    });
    await page.waitForFunction(
        () => Number(document.getElementById('status').dataset.shown) >= 3, null, { timeout: 60000 });
    result.first = await state();
    await page.screenshot({ path: path.join(outDir, 'live_1.png') });
    await page.waitForFunction(
        f => Number(document.getElementById('status').dataset.frame) >= f + 15, result.first.frame,
        { timeout: 60000 });
    // Camera images refresh every 200 ms once loaded; wait until each camera's has arrived.
    await page.waitForFunction(
        () => [...document.querySelectorAll('#cams img')].every(i => Number(i.dataset.loads) > 0),
        null, { timeout: 30000 }).catch(e => { result.camera_wait = String(e); });
    result.second = await state();
    await page.screenshot({ path: path.join(outDir, 'live_2.png') });
  } catch (e) {
    result.failure = String(e);
  }
  await browser.close();
  console.log(JSON.stringify(result));
})();
