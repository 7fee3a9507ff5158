// Stylesheets imported by TypeScript arrive as their text (esbuild's text
// loader, see build.mjs), for constructable stylesheets in a shadow root.
declare module '*.css' {
  const text: string;
  export default text;
}
