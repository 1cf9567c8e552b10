set terminal pngcairo size 1100,500 font 'DejaVu Sans,10'
set output 'split-emulated.png'
set title 'Share of a frame spent rendering, transferring and queueing at 512x512, emulated'
set style data histograms
set style histogram rowstacked
set style fill solid 0.8 border -1
set boxwidth 0.8
set yrange [0:100]
set ylabel 'percent of the frame'
set xtics rotate by -45
set key outside right
plot 'split-emulated.dat' using 2:xtic(1) title 'render', '' using 3 title 'transfer', '' using 4 title 'queue'
