set terminal pngcairo size 1100,650 font 'DejaVu Sans,10'
set output 'fps-loopback.png'
set title 'Frames per second per client, loopback'
set logscale xy
set xlabel 'clients'
set ylabel 'frames per second per client'
set key outside right
set grid
plot 'fps-loopback.dat' index 0 with linespoints dt 1 lc 1 title 'local 128', 'fps-loopback.dat' index 1 with linespoints dt 1 lc 2 title 'local 256', 'fps-loopback.dat' index 2 with linespoints dt 1 lc 3 title 'local 512', 'fps-loopback.dat' index 3 with linespoints dt 1 lc 4 title 'local 640', 'fps-loopback.dat' index 4 with linespoints dt 2 lc 1 title 'ondemand 128', 'fps-loopback.dat' index 5 with linespoints dt 2 lc 2 title 'ondemand 256', 'fps-loopback.dat' index 6 with linespoints dt 2 lc 3 title 'ondemand 512', 'fps-loopback.dat' index 7 with linespoints dt 2 lc 4 title 'ondemand 640', 'fps-loopback.dat' index 8 with linespoints dt 3 lc 1 title 'remote 128', 'fps-loopback.dat' index 9 with linespoints dt 3 lc 2 title 'remote 256', 'fps-loopback.dat' index 10 with linespoints dt 3 lc 3 title 'remote 512', 'fps-loopback.dat' index 11 with linespoints dt 3 lc 4 title 'remote 640'
