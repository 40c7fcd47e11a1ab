# Draws docs/images/panels.png (run from the repository root with matplotlib installed).
import math, matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
th=math.radians(110); L1,L2=500,1000
up1=(math.cos(th),math.sin(th)); lip=(L1*up1[0],L1*up1[1]); top=(lip[0],lip[1]+L2)
fig,ax=plt.subplots(figsize=(6.4,5.2),dpi=110)
ax.plot([0,lip[0],top[0]],[0,lip[1],top[1]],color="#c8a165",lw=7,solid_joinstyle="miter",label="panels (the climbing faces)")
ax.axhline(0,color="#888",lw=1)
ax.text(-560,-40,"floor (z = 0)",color="#555")
for p,lab in [((0,0),"hinge of panel 1 (bottom_mm)"),(lip,"edge = hinge of panel 2")]:
    ax.plot(*p,"o",color="#333"); ax.text(p[0]+25,p[1]-10,lab)
ax.text(top[0]+25,top[1]-10,"A (y = 0)",weight="bold")
def n(deg): t=math.radians(deg); return (-math.sin(t),math.cos(t))
for yv,pan in [(1295,1),(400,2)]:
    along=1500-yv
    if pan==1: base=(along*up1[0],along*up1[1]); nn=n(110); what=f"{along} mm up panel 1"
    else: base=(lip[0],lip[1]+along-L1); nn=n(90); what=f"{along-L1} mm up panel 2"
    ring=(base[0]+nn[0]*60,base[1]+nn[1]*60)
    ax.plot([base[0],ring[0]],[base[1],ring[1]],":",color="#555")
    ax.plot(*ring,"o",mfc="none",mec="#1f5fa8",mew=2,ms=9)
    ax.text(ring[0]-30,ring[1]-10,f"hold y = {yv} mm:\n{1500-yv} mm up the unfolded faces,\n{what}",ha="right",va="center",color="#1f5fa8",fontsize=9)
ax.annotate("",xy=(top[0]+15,lip[1]+30),xytext=(top[0]+15,top[1]-30),arrowprops=dict(arrowstyle="->",color="#333"))
ax.text(top[0]+30,(lip[1]+top[1])/2,"wall y (down\nthe faces)",fontsize=9)
ax.text(170,lip[1]/2-60,"panel 1:\nheight_mm = 500\nincline_deg = 110",fontsize=9)
ax.text(230,lip[1]+L2*0.3,"panel 2:\nheight_mm = 1000\nincline_deg = 90",fontsize=9)
a=[math.radians(d) for d in range(0,111,5)]
ax.plot([90*math.cos(x) for x in a],[90*math.sin(x) for x in a],color="#333",lw=0.8)
ax.text(75,75,"110°",fontsize=9)
ax.set_aspect("equal"); ax.set_xlim(-900,650); ax.set_ylim(-80,1560)
ax.set_xlabel("world y, mm (the climber is on the y < 0 side)"); ax.set_ylabel("world z, mm")
ax.set_title("[[wall.panels]]: a kicker in side view (standoff drawn ×3)",fontsize=10)
fig.tight_layout(); fig.savefig("docs/images/panels.png")
