"""The lab's own modules: measurements and tuning-only data sets that the product does not ship.

Scripts under experiments/ put experiments/ on sys.path and import ``lab.<module>``; the package
(src/riga) never imports this.
"""
