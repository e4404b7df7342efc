"""The web page: plain HTML, JavaScript and CSS (package data, no build step)."""
