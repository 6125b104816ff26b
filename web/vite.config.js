// Builds the static viewer into dist/ with relative asset paths, so `sonomap view` (or any static
// server) can serve it from any prefix. Everything comes from node_modules: nothing is fetched at
// run time.
import { defineConfig } from 'vite';

export default defineConfig({
  base: './',
  build: {
    outDir: 'dist',
    emptyOutDir: true,
    chunkSizeWarningLimit: 1024,
  },
});
